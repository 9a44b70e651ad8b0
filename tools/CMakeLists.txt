# Bench tools. The lockstep runner is a library (the tests drive it) plus a command.
add_library(exc_lockstep STATIC lockstep/scenario.cpp lockstep/lockstep_runner.cpp)
target_include_directories(exc_lockstep PUBLIC lockstep)
target_link_libraries(exc_lockstep PUBLIC exc_firmware exc_plant exc_machine_params)
exc_target_defaults(exc_lockstep)

add_executable(excavator_sim lockstep/main.cpp)
target_link_libraries(excavator_sim PRIVATE exc_lockstep CLI11::CLI11)
exc_target_defaults(excavator_sim)
