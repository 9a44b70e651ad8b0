# Pure algorithms and the control cycle: fixed-size Eigen, no heap on the hot path, no I/O.
add_library(exc_firmware STATIC
  model/excavator_model.cpp
  force_loop/force_loop.cpp
  observers/sliding_mode_observer.cpp
  observers/extended_state_observer.cpp
  contouring/channel_laws.cpp
  contouring/contouring_controller.cpp
  control/joint_pd_controller.cpp
  cycle/control_cycle.cpp
)
target_include_directories(exc_firmware PUBLIC model force_loop observers contouring control cycle)
target_link_libraries(exc_firmware PUBLIC exc_machine_params_types Eigen3::Eigen)
exc_target_defaults(exc_firmware)
