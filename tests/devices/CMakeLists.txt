# Devices of the standard profiles (docs/devices.md): the ECU's side against the plant's.
exc_test(test_cia406 test_cia406.cpp)
target_link_libraries(test_cia406 PRIVATE exc_devices exc_plant_devices)
target_compile_definitions(test_cia406 PRIVATE EXC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The exchange as canmatrix (the shipped DBC) and tshark (Wireshark's CANopen dissector) read it.
add_test(NAME devices_cia406_log_decodes_in_canmatrix_and_tshark
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_cia406_log.py $<TARGET_FILE:test_cia406>
                 ${PROJECT_SOURCE_DIR}/config/devices/cia406_encoders.dbc)
set_tests_properties(devices_cia406_log_decodes_in_canmatrix_and_tshark PROPERTIES TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL")
