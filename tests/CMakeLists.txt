function(exc_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main)
  exc_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

exc_test(test_machine_params test_machine_params.cpp)
target_link_libraries(test_machine_params PRIVATE exc_machine_params)

exc_test(test_excavator_model test_excavator_model.cpp)
target_link_libraries(test_excavator_model PRIVATE exc_firmware exc_machine_params)

if(EXC_BUILD_PLANT)
  exc_test(test_model_vs_mujoco test_model_vs_mujoco.cpp)
  target_link_libraries(test_model_vs_mujoco PRIVATE exc_firmware exc_plant exc_machine_params mujoco::mujoco)

  exc_test(test_hydraulics test_hydraulics.cpp)
  target_link_libraries(test_hydraulics PRIVATE exc_plant exc_machine_params)

  exc_test(test_force_loop test_force_loop.cpp)
  target_link_libraries(test_force_loop PRIVATE exc_firmware exc_plant exc_machine_params)

  exc_test(test_plant test_plant.cpp)
  target_link_libraries(test_plant PRIVATE exc_firmware exc_plant exc_machine_params mujoco::mujoco)

  exc_test(test_closed_loop test_closed_loop.cpp)
  target_link_libraries(test_closed_loop PRIVATE exc_lockstep)
endif()

exc_test(test_contouring test_contouring.cpp)
target_link_libraries(test_contouring PRIVATE exc_firmware exc_machine_params)

if(EXC_BUILD_PLANT)
  exc_test(test_observers test_observers.cpp)
  target_link_libraries(test_observers PRIVATE exc_lockstep)
endif()

exc_test(test_no_allocation test_no_allocation.cpp)
target_link_libraries(test_no_allocation PRIVATE exc_firmware exc_machine_params)

if(EXC_BUILD_PLANT)
  exc_test(test_paper_claims test_paper_claims.cpp)
  target_link_libraries(test_paper_claims PRIVATE exc_lockstep)
endif()
