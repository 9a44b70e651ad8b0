# The simulated side of a run: the scenario file (scenarios/*.toml), its reader and the
# command-line options that choose one; with the plant, the in-process simulator (lockstep/,
# excavator_sim), the plant program (plant_node/, excavator_plant) and the bus fault injector
# (faults/). The reader fills the controller's plain ControllerConfig and the plant's settings;
# it needs neither the plant nor MuJoCo, so the ECU build (EXC_BUILD_PLANT=OFF) has it too, for
# excavator_controller.
add_library(exc_scenario STATIC scenario/scenario.cpp)
target_include_directories(exc_scenario PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_scenario PUBLIC exc_firmware exc_job exc_machine_params)
exc_target_defaults(exc_scenario)

if(EXC_BUILD_PLANT)
  # Fault injection between bus nodes (docs in sim/faults/fault_injector.hpp): bench only, in
  # the plant program, the bench and the in-process runner; never in the controller program.
  add_library(exc_faults STATIC faults/fault_injector.cpp faults/fault_rules.cpp faults/fault_injecting_port.cpp)
  target_include_directories(exc_faults PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(exc_faults PUBLIC exc_protocol exc_hal_interface nlohmann_json::nlohmann_json)
  exc_target_defaults(exc_faults)

  add_library(exc_lockstep STATIC lockstep/run_metrics.cpp lockstep/csv_writer.cpp lockstep/signal_activity.cpp lockstep/lockstep_runner.cpp)
  target_include_directories(exc_lockstep PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(exc_lockstep PUBLIC exc_controller_node exc_scenario exc_plant exc_hal exc_machine_params exc_controller_loop exc_faults
                        nlohmann_json::nlohmann_json Threads::Threads)
  exc_target_defaults(exc_lockstep)

  add_executable(excavator_sim lockstep/main.cpp)
  target_link_libraries(excavator_sim PRIVATE exc_lockstep CLI11::CLI11)
  exc_target_defaults(excavator_sim)

  # The plant program: the simulated machine as a node on a bus (the bench runs it).
  add_executable(excavator_plant plant_node/plant_main.cpp)
  target_link_libraries(excavator_plant PRIVATE exc_lockstep exc_hal CLI11::CLI11)
  exc_target_defaults(excavator_plant)
endif()
