# Configuration and command line: unknown keys, out-of-range gains, an infeasible bound, a
# non-positive period and a bus that does not exist are refused before anything moves, with a
# message naming the key or option and the bad value.

# The readers (both files, every section, every number) and the start check against the
# controller node's own refusal to arm.
exc_test(test_config_refusals test_config_refusals.cpp)
target_link_libraries(test_config_refusals PRIVATE exc_controller_node exc_scenario exc_machine_params)

if(EXC_BUILD_PLANT)
  # exc_refusal(NAME PROGRAM target STATUS rc MATCHES regex [NOT regex...] [EDIT file sed-expr]
  #             [HUB [EXPECT_JOIN]] ARGS ...): refuses.sh on the program (see there). HUB: a hub
  #             listens on a port of the pool (exc_add_udp_test), which @UDP_PORT@ in ARGS stands for.
  # Square brackets must pair up in every argument (CMake's lists do not split inside them).
  function(exc_refusal name)
    cmake_parse_arguments(PARSE_ARGV 1 R "EXPECT_JOIN;HUB" "PROGRAM;STATUS;MATCHES" "NOT;EDIT;ARGS")
    set(opts)
    foreach(n IN LISTS R_NOT)
      list(APPEND opts --not "${n}")
    endforeach()
    if(R_EDIT)
      list(APPEND opts --edit ${R_EDIT})
    endif()
    if(R_HUB)
      list(APPEND opts --hub $<TARGET_FILE:udp_bus_hub> @UDP_PORT@)
    endif()
    if(R_EXPECT_JOIN)
      list(APPEND opts --expect-join)
    endif()
    set(command bash ${CMAKE_CURRENT_SOURCE_DIR}/refuses.sh ${opts} ${R_STATUS} "${R_MATCHES}" --
                $<TARGET_FILE:${R_PROGRAM}> ${R_ARGS})
    string(FIND "${command}" "@UDP_PORT@" port_at)
    if(port_at EQUAL -1)
      add_test(NAME ${name} COMMAND ${command})
    else()
      exc_add_udp_test(${name} ${command})
    endif()
  endfunction()

  # Bad files made from the live ones (refuses.sh --edit: the edit must apply).
  set(case1 ${PROJECT_SOURCE_DIR}/scenarios/case1_horizontal.toml)
  set(machine ${PROJECT_SOURCE_DIR}/config/machine.toml)
  set(off_contour "s/^# No \\[initial\\].*/[initial]\\nq_deg = [25.0, -80.0, -40.0]/")
  set(off_contour_says "bounds\\.normal_mm\\[0\\] \\(b0\\): \\|eps_n\\(0\\)\\| = [0-9.]+ mm >= b_n\\(0\\) = 20 mm at initial\\.q_deg = \\[25, -80, -40\\]")
  set(unknown_key "s/^\\[controller\\]$/[controller]\\nforce_loop_gian_1_s = 300.0/")
  set(unknown_key_says "controller\\.force_loop_gian_1_s: unknown key")
  set(big_gain "s/^force_loop_gain_1_s = 300.0/force_loop_gain_1_s = 9000.0/")
  set(big_gain_says "controller\\.force_loop_gain_1_s = 9000 is out of range \\[1, 5000\\]")
  set(zero_move_time "s/^move_time_s = 8.0/move_time_s = 0.0/")
  set(zero_move_time_says "reference\\.move_time_s = 0 is out of range \\[0\\.01, 3600\\]")
  set(machine_unknown_key "s/^\\[valve\\]$/[valve]\\nspool_time_constnat_ms = 3.0/")
  set(machine_unknown_key_says "valve\\.spool_time_constnat_ms: unknown key")
  set(machine_zero_time_constant "s/^spool_time_constant_ms = 3.0/spool_time_constant_ms = 0.0/")
  set(machine_zero_time_constant_says "valve\\.spool_time_constant_ms = 0 is out of range \\[0\\.1, 200\\]")
  set(driver_timeout "s/^command_timeout_periods = 3 /command_timeout_periods = 5 /")
  set(driver_timeout_says "valve_driver\\.command_timeout_periods \\(5\\) must be at most 3")
  set(input_vs_driver "s/^input_timeout_periods = 3 /input_timeout_periods = 4 /")
  set(input_vs_driver_says "supervisor\\.input_timeout_periods \\(4\\) must not exceed valve_driver\\.command_timeout_periods \\(3\\)")
  set(no_can "--bus socketcan:nosuchcan0: socketcan:nosuchcan0 \\([a-z ]+\\): (cannot open a CAN_RAW socket for interface 'nosuchcan0' \\(Address family not supported by protocol\\): this kernel has no AF_CAN|no CAN interface 'nosuchcan0' \\(No such device\\))")

  # The check of the check: a controller that opens the bus before it fails is caught by the hub.
  exc_refusal(cli_refusal_hub_sees_a_program_that_opened_the_bus PROGRAM excavator_controller HUB EXPECT_JOIN
              STATUS 2 MATCHES "cannot create the black-box log"
              ARGS --case 1 --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep --blackbox /nonexistent/dir/bb.log)

  # excavator_controller: bad files and options exit 2 before the bus is opened (the hub sees no
  # node); a bus that does not exist exits 2 naming it.
  exc_refusal(cli_controller_refuses_an_infeasible_start PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${off_contour_says}" EDIT ${case1} "${off_contour}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_an_unknown_scenario_key PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${unknown_key_says}" EDIT ${case1} "${unknown_key}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_an_out_of_range_gain PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${big_gain_says}" EDIT ${case1} "${big_gain}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_a_zero_move_time PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${zero_move_time_says}" EDIT ${case1} "${zero_move_time}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_an_unknown_machine_key PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${machine_unknown_key_says}" EDIT ${machine} "${machine_unknown_key}"
              ARGS --case 1 --machine @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_a_zero_machine_time_constant PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "${machine_zero_time_constant_says}" EDIT ${machine} "${machine_zero_time_constant}"
              ARGS --case 1 --machine @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_a_nan_sample_offset PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "--sample-offset-us: nan is not a finite number in \\[10, 900\\]"
              ARGS --case 1 --bus udp:127.0.0.1:@UDP_PORT@ --sample-offset-us nan)
  exc_refusal(cli_controller_refuses_a_zero_lockstep_timeout PROGRAM excavator_controller HUB
              STATUS 2 MATCHES "--lockstep-timeout-s: 0 is not in \\[0\\.01, 600\\]"
              ARGS --case 1 --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep --lockstep-timeout-s 0)
  exc_refusal(cli_controller_refuses_an_infinite_spin PROGRAM excavator_controller
              STATUS 2 MATCHES "--spin-us: inf is not a finite number in \\[0, 500\\]" ARGS --case 1 --spin-us inf)
  exc_refusal(cli_controller_refuses_a_nan_duration PROGRAM excavator_controller
              STATUS 2 MATCHES "--duration: nan is not a finite number in \\[0\\.001, 3600\\]" ARGS --case 1 --duration nan)
  exc_refusal(cli_controller_refuses_a_cpu_it_does_not_have PROGRAM excavator_controller
              STATUS 2 MATCHES "--cpu: Value 4096 not in range -1 to [0-9]+" ARGS --case 1 --cpu 4096)
  exc_refusal(cli_controller_refuses_a_missing_socketcan_interface PROGRAM excavator_controller
              STATUS 2 MATCHES "${no_can}" ARGS --case 1 --bus socketcan:nosuchcan0 --mode lockstep)
  exc_refusal(cli_controller_refuses_a_bare_interface_name PROGRAM excavator_controller
              STATUS 2 MATCHES "--bus: bus 'vcan9': expected socketcan:<if>, udp\\[:<host>:<port>\\] or auto \\(did you mean socketcan:vcan9\\?\\)"
              ARGS --case 1 --bus vcan9 --mode lockstep)
  exc_refusal(cli_controller_refuses_a_bad_udp_host PROGRAM excavator_controller
              STATUS 2 MATCHES "--bus: bus 'udp:999\\.1\\.1\\.1:1': '999\\.1\\.1\\.1' is not an IPv4 address"
              ARGS --case 1 --bus udp:999.1.1.1:1 --mode lockstep)
  exc_refusal(cli_controller_refuses_udp_port_zero PROGRAM excavator_controller
              STATUS 2 MATCHES "--bus: bus 'udp:127\\.0\\.0\\.1:0': port '0' is not in 1\\.\\.65535"
              ARGS --case 1 --bus udp:127.0.0.1:0 --mode lockstep)
  exc_refusal(cli_controller_refuses_a_garbage_bus PROGRAM excavator_controller
              STATUS 2 MATCHES "--bus: bus 'x!y': expected socketcan:<if>" ARGS --case 1 --bus x!y --mode lockstep)

  # excavator_plant: the same before it opens the bus or builds the plant.
  exc_refusal(cli_plant_refuses_an_infeasible_start PROGRAM excavator_plant HUB
              STATUS 2 MATCHES "${off_contour_says}" EDIT ${case1} "${off_contour}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_plant_refuses_an_unknown_scenario_key PROGRAM excavator_plant HUB
              STATUS 2 MATCHES "${unknown_key_says}" EDIT ${case1} "${unknown_key}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_plant_refuses_a_zero_machine_time_constant PROGRAM excavator_plant HUB
              STATUS 2 MATCHES "${machine_zero_time_constant_says}" EDIT ${machine} "${machine_zero_time_constant}"
              ARGS --case 1 --machine @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  # The valve driver's timeout is the machine file's; a combination that switches a protection
  # off is refused by every program that reads the file, naming the keys.
  exc_refusal(cli_plant_refuses_a_driver_timeout_over_3_periods PROGRAM excavator_plant HUB
              STATUS 2 MATCHES "${driver_timeout_says}" EDIT ${machine} "${driver_timeout}"
              ARGS --case 1 --machine @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@ --mode lockstep)
  exc_refusal(cli_controller_refuses_an_input_timeout_beyond_the_drivers PROGRAM excavator_controller
              STATUS 2 MATCHES "${input_vs_driver_says}" EDIT ${machine} "${input_vs_driver}"
              ARGS --case 1 --machine @EDITED@ --mode lockstep)
  exc_refusal(cli_plant_refuses_a_negative_idle_timeout PROGRAM excavator_plant
              STATUS 2 MATCHES "--idle-timeout-s: -1 is not in \\[0\\.1, 3600\\]" ARGS --case 1 --idle-timeout-s -1)
  exc_refusal(cli_plant_refuses_an_infinite_actuation_offset PROGRAM excavator_plant
              STATUS 2 MATCHES "--actuation-offset-us: inf is not a finite number in \\[0, 5000\\]"
              ARGS --case 1 --actuation-offset-us inf)
  exc_refusal(cli_plant_refuses_a_missing_socketcan_interface PROGRAM excavator_plant
              STATUS 2 MATCHES "${no_can}" ARGS --case 1 --bus socketcan:nosuchcan0 --mode lockstep)
  exc_refusal(cli_plant_refuses_a_bare_interface_name PROGRAM excavator_plant
              STATUS 2 MATCHES "--bus: bus 'vcan9': .*\\(did you mean socketcan:vcan9\\?\\)" ARGS --case 1 --bus vcan9)
  exc_refusal(cli_plant_refuses_udp_port_zero PROGRAM excavator_plant
              STATUS 2 MATCHES "--bus: bus 'udp:127\\.0\\.0\\.1:0': port '0' is not in 1\\.\\.65535" ARGS --case 1 --bus udp:127.0.0.1:0)

  # excavator_bench: refused before it starts the hub or any process (it says "bus ..." then).
  exc_refusal(cli_bench_refuses_an_infeasible_start PROGRAM excavator_bench NOT "excavator_bench: bus " "\\[excavator_[a-z]+\\]"
              STATUS 2 MATCHES "${off_contour_says}" EDIT ${case1} "${off_contour}"
              ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@)
  exc_refusal(cli_bench_refuses_an_out_of_range_gain PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "${big_gain_says}" EDIT ${case1} "${big_gain}" ARGS --scenario @EDITED@ --bus udp:127.0.0.1:@UDP_PORT@)
  exc_refusal(cli_bench_refuses_a_nan_spin PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "--spin-us: nan is not a finite number in \\[0, 500\\]" ARGS --case 1 --spin-us nan)
  exc_refusal(cli_bench_refuses_a_negative_actuation_offset PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "--actuation-offset-us: -1 is not in \\[0, 5000\\]" ARGS --case 1 --actuation-offset-us -1)
  exc_refusal(cli_bench_refuses_a_missing_socketcan_interface PROGRAM excavator_bench NOT "excavator_bench: bus " "\\[excavator_[a-z]+\\]"
              STATUS 2 MATCHES "${no_can}" ARGS --case 1 --bus socketcan:nosuchcan0)
  exc_refusal(cli_bench_refuses_a_bare_interface_name PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "--bus: bus 'vcan9': .*\\(did you mean socketcan:vcan9\\?\\)" ARGS --case 1 --bus vcan9)
  exc_refusal(cli_bench_refuses_a_bad_udp_host PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "'999\\.1\\.1\\.1' is not an IPv4 address" ARGS --case 1 --bus udp:999.1.1.1:1)
  exc_refusal(cli_bench_refuses_udp_port_zero PROGRAM excavator_bench NOT "excavator_bench: bus "
              STATUS 2 MATCHES "port '0' is not in 1\\.\\.65535" ARGS --case 1 --bus udp:127.0.0.1:0)
  # A UDP address the bench's own hub cannot listen on: refused before the plant or controller start.
  exc_refusal(cli_bench_refuses_a_udp_address_it_cannot_listen_on PROGRAM excavator_bench NOT "\\[excavator_[a-z]+\\]"
              STATUS 2 MATCHES "--bus udp:192\\.0\\.2\\.1:29714: the UDP bus hub did not start" ARGS --case 1 --bus udp:192.0.2.1:29714)

  # excavator_sim (in process, no bus) and excavator_replay.
  exc_refusal(cli_sim_refuses_an_infeasible_start PROGRAM excavator_sim
              STATUS 2 MATCHES "${off_contour_says}" EDIT ${case1} "${off_contour}" ARGS --scenario @EDITED@ --quiet)
  # SMOC's tangential channel is a PD law: the controller arms there, so only the normal bound counts.
  exc_refusal(cli_sim_refuses_an_infeasible_start_for_smoc_on_the_normal_bound_only PROGRAM excavator_sim
              NOT "tangential_mm" STATUS 2 MATCHES "barrier law of 'smoc'" EDIT ${case1} "${off_contour}"
              ARGS --scenario @EDITED@ --controller smoc --quiet)
  exc_refusal(cli_sim_refuses_an_unknown_scenario_key PROGRAM excavator_sim
              STATUS 2 MATCHES "${unknown_key_says}" EDIT ${case1} "${unknown_key}" ARGS --scenario @EDITED@ --quiet)
  exc_refusal(cli_sim_refuses_a_nan_answer_loss PROGRAM excavator_sim
              STATUS 2 MATCHES "--answer-loss: nan is not a finite number in \\[0, 1\\]" ARGS --case 1 --answer-loss nan)
  exc_refusal(cli_sim_refuses_a_nan_actuation_offset PROGRAM excavator_sim
              STATUS 2 MATCHES "--actuation-offset-us: nan is not a finite number" ARGS --case 1 --actuation-offset-us nan)
  exc_refusal(cli_sim_refuses_a_zero_duration PROGRAM excavator_sim
              STATUS 2 MATCHES "--duration: 0 is not in \\[0\\.001, 3600\\]" ARGS --case 1 --duration 0)
  exc_refusal(cli_sim_refuses_an_endless_encoder_dropout PROGRAM excavator_sim
              STATUS 2 MATCHES "--encoder-dropout: 'arm:0:inf' is not JOINT:FROM:TO" ARGS --case 1 --encoder-dropout arm:0:inf)
  exc_refusal(cli_replay_refuses_an_infeasible_start PROGRAM excavator_replay
              STATUS 2 MATCHES "${off_contour_says}" EDIT ${case1} "${off_contour}"
              ARGS ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log --scenario @EDITED@)
  exc_refusal(cli_replay_refuses_a_bad_option_with_status_2 PROGRAM excavator_replay
              STATUS 2 MATCHES "--dbc: File does not exist: /nonexistent.dbc"
              ARGS ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log --case 1 --dbc /nonexistent.dbc)

  # The userspace bus's hub, and the log tools on a bus that does not exist.
  exc_refusal(cli_hub_refuses_a_nan_drop_probability PROGRAM udp_bus_hub
              STATUS 2 MATCHES "--drop-probability: nan is not a probability in \\[0, 1\\]" ARGS --listen 127.0.0.1:@UDP_PORT@ --drop-probability nan)
  exc_refusal(cli_hub_refuses_an_address_it_cannot_listen_on PROGRAM udp_bus_hub NOT "listening"
              STATUS 2 MATCHES "cannot listen on 192\\.0\\.2\\.1:29716" ARGS --listen 192.0.2.1:29716)
  exc_refusal(cli_canrecord_refuses_a_missing_socketcan_interface PROGRAM canrecord NOT "recording"
              STATUS 2 MATCHES "--bus socketcan:nosuchcan0: socketcan:nosuchcan0 \\(canrecord\\): .*nosuchcan0"
              ARGS --bus socketcan:nosuchcan0 -o /dev/null)
  exc_refusal(cli_canrecord_refuses_a_bare_interface_name PROGRAM canrecord
              STATUS 2 MATCHES "--bus: bus 'vcan9': .*\\(did you mean socketcan:vcan9\\?\\)" ARGS --bus vcan9 -o /dev/null)
  exc_refusal(cli_canrecord_refuses_a_nan_duration PROGRAM canrecord
              STATUS 2 MATCHES "--duration: nan is not a number" ARGS --bus udp:127.0.0.1:@UDP_PORT@ -o /dev/null --duration nan)
  exc_refusal(cli_canrecord_refuses_a_negative_count PROGRAM canrecord
              STATUS 2 MATCHES "--count: Value -1 not in range 0" ARGS --bus udp:127.0.0.1:@UDP_PORT@ -o /dev/null --count -1)
  exc_refusal(cli_canplay_refuses_a_missing_socketcan_interface PROGRAM canplay NOT "sent [1-9]"
              STATUS 2 MATCHES "--bus socketcan:nosuchcan0: socketcan:nosuchcan0 \\(canplay\\): .*nosuchcan0"
              ARGS -I ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log --bus socketcan:nosuchcan0)
  exc_refusal(cli_canplay_refuses_udp_port_zero PROGRAM canplay
              STATUS 2 MATCHES "--bus: bus 'udp:127\\.0\\.0\\.1:0': port '0' is not in 1\\.\\.65535"
              ARGS -I ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log --bus udp:127.0.0.1:0)
  exc_refusal(cli_canplay_refuses_a_nan_speed PROGRAM canplay
              STATUS 2 MATCHES "--speed: nan is not a number"
              ARGS -I ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log --bus udp:127.0.0.1:@UDP_PORT@ --speed nan)
  exc_refusal(cli_candiff_refuses_a_nan_tolerance PROGRAM candiff
              STATUS 2 MATCHES "--tolerance-us: nan is not a number"
              ARGS ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log ${PROJECT_SOURCE_DIR}/tests/golden/case1_proposed.log
                   --timestamps --tolerance-us nan)
  exc_refusal(cli_busload_refuses_a_nan_bitrate PROGRAM busload
              STATUS 2 MATCHES "--bitrate: nan is not a positive bit rate" ARGS --bitrate nan)
  exc_refusal(cli_operator_refuses_a_nan_timeout PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--timeout-s: nan is not a finite number in \\[0\\.01, 600\\]"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --status --timeout-s nan)
  # excavator_operator's heartbeat options: refused before the bus is opened (the hub sees no node).
  set(operator_zero_heartbeat "s/^heartbeat_period_ms = 50.0/heartbeat_period_ms = 0.0/")
  exc_refusal(cli_operator_refuses_a_nan_hold PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--hold: nan is not a finite number in \\[0, 604800\\]"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --hold nan)
  exc_refusal(cli_operator_refuses_a_zero_heartbeat_period PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--heartbeat-ms: 0 is not in \\[1, 10000\\]"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --heartbeat-ms 0)
  exc_refusal(cli_operator_refuses_a_zero_machine_heartbeat PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "operator\\.heartbeat_period_ms = 0 is out of range \\[1, 10000\\]"
              EDIT ${machine} "${operator_zero_heartbeat}"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --hold 1 --machine @EDITED@)
  exc_refusal(cli_operator_refuses_both_heartbeat_sources PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--machine excludes --heartbeat-ms|--heartbeat-ms excludes --machine"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --heartbeat-ms 50 --machine ${machine})
  exc_refusal(cli_operator_refuses_arm_with_estop PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--arm excludes --estop" ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --estop)
  exc_refusal(cli_operator_refuses_hold_with_status PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--status excludes --hold|--hold excludes --status" ARGS --bus udp:127.0.0.1:@UDP_PORT@ --status --hold 1)
  exc_refusal(cli_operator_refuses_wait_mode_without_a_request PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--wait-mode: needs a request to send" ARGS --bus udp:127.0.0.1:@UDP_PORT@ --wait-mode armed --hold 1)
  exc_refusal(cli_operator_refuses_a_timeout_without_a_wait PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--timeout-s: only with --wait-mode, --status or --job" ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --timeout-s 2)
  exc_refusal(cli_operator_refuses_a_counter_file_it_cannot_create PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--counter-file /nonexistent/dir/op\\.counter: cannot be created"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --counter-file /nonexistent/dir/op.counter)
  exc_refusal(cli_operator_refuses_a_bad_counter_in_its_file PROGRAM excavator_operator HUB
              STATUS 2 MATCHES "--counter-file .*: alive counter 15 outside 0\\.\\.14"
              EDIT ${machine} "1,$c 15" ARGS --bus udp:127.0.0.1:@UDP_PORT@ --arm --counter-file @EDITED@)
  add_test(NAME cli_operator_help_describes_the_heartbeat COMMAND excavator_operator --help)
  set_tests_properties(cli_operator_help_describes_the_heartbeat PROPERTIES PASS_REGULAR_EXPRESSION
                       "heartbeat.*edge.*--arm.*--disarm.*--status.*--estop.*--wait-mode.*--hold.*--machine.*--heartbeat-ms")
  # The frames it sends (recorded): a heartbeat before each request, the heartbeat's period, the
  # alive counter across invocations, SIGTERM ending --hold 0.
  exc_add_udp_test(cli_operator_heartbeat_frames
                   bash ${CMAKE_CURRENT_SOURCE_DIR}/operator_heartbeat.sh ${CMAKE_BINARY_DIR}/bin @UDP_PORT@)
  set_tests_properties(cli_operator_heartbeat_frames PROPERTIES TIMEOUT 60)
  exc_refusal(cli_sync_standby_refuses_a_nan_period PROGRAM excavator_sync_standby HUB
              STATUS 2 MATCHES "--period-ms: nan is not a finite number in \\[0\\.1, 1000\\]"
              ARGS --bus udp:127.0.0.1:@UDP_PORT@ --period-ms nan)
endif()
if(EXC_BUILD_PLANT)
  # Jobs from the operator program to the real controller over the UDP bus.
  exc_add_udp_test(cli_operator_sends_jobs bash ${CMAKE_CURRENT_SOURCE_DIR}/operator_jobs.sh ${CMAKE_BINARY_DIR}/bin @UDP_PORT@)
  set_tests_properties(cli_operator_sends_jobs PROPERTIES TIMEOUT 60)
endif()

# The README's programs table names every program built; every program's --help works; every option
# the README and docs/ quote for one of them is one its --help lists. With the plant, so that the
# whole set is built (benchmark_firmware too: with Google Benchmark); natively only.
if(EXC_BUILD_PLANT AND NOT CMAKE_CROSSCOMPILING AND TARGET benchmark_firmware)
  add_test(NAME docs_match_programs
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs_match_programs.py ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
endif()
