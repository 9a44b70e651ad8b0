# Replay: golden logs (tests/golden/manifest.txt) replayed through the controller, bit for bit
# (also in the ECU build, under qemu-user); the replay's own checks; with the plant: bench runs'
# black boxes replayed, the recorder's determinism.
exc_test(test_replay test_replay.cpp)
target_link_libraries(test_replay PRIVATE exc_replay)
# A new manifest line (tools/replay/add_golden.sh) re-runs cmake by itself.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/golden/manifest.txt)
file(STRINGS ${PROJECT_SOURCE_DIR}/tests/golden/manifest.txt golden_lines REGEX "^[a-z]")
foreach(line IN LISTS golden_lines)
  string(REPLACE "|" ";" parts "${line}")
  list(GET parts 0 golden_name)
  list(GET parts 1 golden_scenario)
  string(STRIP "${golden_name}" golden_name)
  string(REPLACE "tests/golden/" "${PROJECT_SOURCE_DIR}/tests/golden/" golden_scenario "${golden_scenario}")
  separate_arguments(golden_args UNIX_COMMAND "${golden_scenario}")
  add_test(NAME replay_golden_${golden_name}
           COMMAND excavator_replay ${PROJECT_SOURCE_DIR}/tests/golden/${golden_name}.log ${golden_args})
endforeach()
add_test(NAME cli_replay_needs_a_scenario COMMAND excavator_replay ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log)
set_tests_properties(cli_replay_needs_a_scenario PROPERTIES PASS_REGULAR_EXPRESSION "give a scenario")
add_test(NAME cli_replay_names_a_missing_log COMMAND excavator_replay /nonexistent.log --case 1)
set_tests_properties(cli_replay_names_a_missing_log PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent.log")
if(EXC_BUILD_PLANT)
  add_test(NAME replay_goldens_match_a_fresh_recording
           COMMAND bash ${PROJECT_SOURCE_DIR}/tools/replay/regolden.sh --check --bin ${CMAKE_BINARY_DIR}/bin)
  add_test(NAME replay_golden_scripts
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/golden_scripts.sh ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR})
  exc_add_udp_test(replay_bench_lockstep_blackbox
                   bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_blackbox_replays.sh ${CMAKE_BINARY_DIR}/bin lockstep @UDP_PORT@)
  exc_add_udp_test(replay_bench_realtime_blackbox
                   bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_blackbox_replays.sh ${CMAKE_BINARY_DIR}/bin realtime @UDP_PORT@)
  set_tests_properties(replay_bench_realtime_blackbox PROPERTIES RUN_SERIAL TRUE)
  exc_add_udp_test(replay_blackbox_writes_off_the_loop_thread
                   bash ${CMAKE_CURRENT_SOURCE_DIR}/blackbox_writes_off_the_loop_thread.sh ${CMAKE_BINARY_DIR}/bin @UDP_PORT@)
endif()
