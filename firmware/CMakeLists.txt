# Pure algorithms and the control cycle: fixed-size Eigen, no heap on the hot path, no I/O.
add_library(exc_firmware STATIC
  model/excavator_model.cpp
  force_loop/force_loop.cpp
  observers/adaptive_low_pass.cpp
  observers/sliding_mode_observer.cpp
  observers/extended_state_observer.cpp
  observers/super_twisting_observer.cpp
  contouring/channel_laws.cpp
  contouring/contouring_controller.cpp
  contouring/contour_check.cpp
  control/joint_pd_controller.cpp
  control/approach_move.cpp
  cycle/control_cycle.cpp
  supervisor/supervisor.cpp
)
target_include_directories(exc_firmware PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_firmware PUBLIC exc_machine_params_types Eigen3::Eigen)
exc_target_defaults(exc_firmware)

# Jobs sent at run time: the definition as the bus carries it, its transfer, its contour.
add_library(exc_job STATIC job/job_definition.cpp)
target_include_directories(exc_job PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_job PUBLIC exc_firmware exc_protocol)
exc_target_defaults(exc_job)

# Devices of the standard profiles as the ECU drives them (docs/devices.md): frames in, frames out.
add_library(exc_devices STATIC devices/cia406_master.cpp devices/canopen_encoders.cpp devices/srdo_consumer.cpp devices/j1939_valve_master.cpp)
target_include_directories(exc_devices PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_devices PUBLIC exc_protocol exc_hal_interface)  # hal/frame_ring.hpp
exc_target_defaults(exc_devices)

# The controller as a bus node (frames in, frames out), configured by a plain ControllerConfig.
add_library(exc_controller_node STATIC node/controller_node.cpp)
target_include_directories(exc_controller_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_controller_node PUBLIC exc_firmware exc_job exc_protocol exc_hal exc_devices)
exc_target_defaults(exc_controller_node)

# The loop shells' record of a period (the node's state after end_cycle, for telemetry).
add_library(exc_node_telemetry STATIC app/node_telemetry.cpp)
target_include_directories(exc_node_telemetry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_node_telemetry PUBLIC exc_controller_node)
exc_target_defaults(exc_node_telemetry)

# The black box: a lock-free ring the cycle records frames into (header only).
add_library(exc_blackbox INTERFACE)
target_include_directories(exc_blackbox INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_blackbox INTERFACE exc_protocol_frame)

# The ECU program's loop shell: the node on a CAN port, paced in real time or lockstep.
add_library(exc_controller_loop STATIC app/controller_loop.cpp)
target_include_directories(exc_controller_loop PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_controller_loop PUBLIC exc_controller_node exc_node_telemetry exc_hal exc_blackbox exc_protocol)
exc_target_defaults(exc_controller_loop)

# The ECU program; as a program (not a library) it reads its scenario file (sim/) and options.
add_executable(excavator_controller app/controller_main.cpp)
target_link_libraries(excavator_controller PRIVATE exc_controller_loop exc_scenario CLI11::CLI11 nlohmann_json::nlohmann_json)
exc_target_defaults(excavator_controller)
