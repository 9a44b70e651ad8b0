# The simulated machine: MuJoCo multibody + our hydraulics + sensors. Bench only (not on the ECU).
add_library(exc_plant STATIC mjcf_builder.cpp hydraulics.cpp sensors.cpp plant.cpp plant_node.cpp valve_driver.cpp)
target_include_directories(exc_plant PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(exc_plant PUBLIC exc_machine_params_types exc_protocol exc_plant_devices PRIVATE mujoco::mujoco)
exc_target_defaults(exc_plant)
