# Devices of the standard profiles (docs/devices.md): the ECU's side against the plant's.
exc_test(test_cia406 test_cia406.cpp)
target_link_libraries(test_cia406 PRIVATE exc_devices exc_plant_devices)
target_compile_definitions(test_cia406 PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

exc_test(test_cia406_srdo test_cia406_srdo.cpp)
target_link_libraries(test_cia406_srdo PRIVATE exc_devices exc_plant_devices)
target_compile_definitions(test_cia406_srdo PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

exc_test(test_srdo test_srdo.cpp)
target_link_libraries(test_srdo PRIVATE exc_devices exc_plant_devices)
target_compile_definitions(test_srdo PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

exc_test(test_j1939_valve test_j1939_valve.cpp)
target_link_libraries(test_j1939_valve PRIVATE exc_devices exc_plant_devices)
target_compile_definitions(test_j1939_valve PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Each profile's exchange as canmatrix (the shipped DBC) and tshark (Wireshark's dissector) read it
# (host tools running the test binary: not in a cross build).
if(CMAKE_CROSSCOMPILING)
  return()
endif()
foreach(profile cia406 j1939)
  set(test_bin test_cia406)
  set(dbc cia406_encoders.dbc)
  if(profile STREQUAL j1939)
    set(test_bin test_j1939_valve)
    set(dbc j1939_valves.dbc)
  endif()
  add_test(NAME devices_${profile}_log_decodes_in_canmatrix_and_tshark
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_device_log.py ${profile} $<TARGET_FILE:${test_bin}>
                   ${PROJECT_SOURCE_DIR}/config/devices/${dbc})
  set_tests_properties(devices_${profile}_log_decodes_in_canmatrix_and_tshark PROPERTIES TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL")
endforeach()
# SRDO frames: canmatrix only. Wireshark's CANopen dissector has no SRDO: it reads 0x141 as
# function code 2 of node 0x41, type unknown, and calls the frame malformed.
add_test(NAME devices_srdo_log_decodes_in_canmatrix
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_device_log.py srdo $<TARGET_FILE:test_srdo>
                 ${PROJECT_SOURCE_DIR}/config/devices/cia406_encoders.dbc)
set_tests_properties(devices_srdo_log_decodes_in_canmatrix PROPERTIES TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL")
