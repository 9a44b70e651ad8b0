# The live view (tools/view, docs/view.md). The browser tests drive Debian's headless Chromium with
# puppeteer-core (npm, installed here by tools/setup.sh) and judge the page against the bus
# (view_check.py: canmatrix's decode of the controller's black box). PROCESSORS 2: Chromium and
# a bench fill both cores. The page's TCP port is the test's pool port (TCP and UDP ports are
# separate spaces, so the pool keeps them apart too).
if(NOT TARGET excavator_view)
  return()
endif()
foreach(what live fault log vendor)
  exc_add_udp_test(view_browser_${what}
                   bash ${CMAKE_CURRENT_SOURCE_DIR}/view_browser.sh ${CMAKE_BINARY_DIR}/bin @UDP_PORT@ @UDP_PORT@ ${what})
  set_tests_properties(view_browser_${what} PROPERTIES PROCESSORS 2 TIMEOUT 240 FAIL_REGULAR_EXPRESSION "FAIL"
                       ENVIRONMENT "EXC_TEST_OUTPUT=${CMAKE_BINARY_DIR}/test_output/view_browser_${what}")
endforeach()
# Bad input to the HTTP side: refused with a message, never a crash.
exc_add_udp_test(view_http_bad_input /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/http_input.py ${CMAKE_BINARY_DIR}/bin @UDP_PORT@)
set_tests_properties(view_http_bad_input PROPERTIES TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL")
# The command lines refuse what they cannot do, naming the option.
add_test(NAME cli_view_rejects_bad_bus COMMAND excavator_view --bus foo)
set_tests_properties(cli_view_rejects_bad_bus PROPERTIES PASS_REGULAR_EXPRESSION "--bus: bus 'foo': expected")
add_test(NAME cli_view_rejects_missing_assets COMMAND excavator_view --assets /nonexistent --log ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log)
set_tests_properties(cli_view_rejects_missing_assets PROPERTIES PASS_REGULAR_EXPRESSION "--assets /nonexistent: no index.html")
add_test(NAME cli_bench_help_names_the_view COMMAND excavator_bench --help)
set_tests_properties(cli_bench_help_names_the_view PROPERTIES PASS_REGULAR_EXPRESSION "--view-hold")
# The view's model on its own.
exc_test(test_view_state test_view_state.cpp)
target_link_libraries(test_view_state PRIVATE exc_view)
target_compile_definitions(test_view_state PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
