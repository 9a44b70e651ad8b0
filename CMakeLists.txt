cmake_minimum_required(VERSION 3.25)
project(excavator_adrc LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Every program in one folder: the bench starts its siblings from there.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The plant simulator and plotting are bench-only; an ECU build turns them off.
option(EXC_BUILD_PLANT "Build the MuJoCo plant simulator and the bench tools" ON)
option(EXC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EXC_WERROR "Treat warnings as errors (the presets and CI turn it on; off for packagers)" OFF)

set(EXC_WARNINGS -Wall -Wextra -pedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(EXC_WERROR)
  list(APPEND EXC_WARNINGS -Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # header only: the programs' JSON summaries
find_package(Threads REQUIRED)
if(CMAKE_CROSSCOMPILING)
  # The ECU build: toml++ header-only (Debian's libtomlplusplus is built for this machine only).
  find_path(EXC_TOMLPLUSPLUS_INCLUDE toml++/toml.h REQUIRED)
  add_library(tomlplusplus::tomlplusplus INTERFACE IMPORTED)
  target_include_directories(tomlplusplus::tomlplusplus INTERFACE ${EXC_TOMLPLUSPLUS_INCLUDE})
  target_compile_definitions(tomlplusplus::tomlplusplus INTERFACE TOML_HEADER_ONLY=1)
else()
  find_package(tomlplusplus REQUIRED)
endif()
if(EXC_BUILD_PLANT)
  find_package(benchmark REQUIRED)
  find_package(mujoco REQUIRED)
endif()
if(EXC_BUILD_TESTS)
  if(CMAKE_CROSSCOMPILING)
    # GoogleTest from Debian's source package (googletest), built for the target.
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)  # makes GTest::*
  else()
    find_package(GTest REQUIRED)
  endif()
  enable_testing()
  include(GoogleTest)
endif()

# The machine's one parameter file; tests and tools find it through this define.
set(EXC_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

function(exc_target_defaults target)
  target_compile_options(${target} PRIVATE ${EXC_WARNINGS})
  target_compile_definitions(${target} PRIVATE EXC_SOURCE_DIR="${EXC_SOURCE_DIR}")
endfunction()

add_subdirectory(machine_params)
add_subdirectory(protocol)
add_subdirectory(firmware)
add_subdirectory(hal)
add_subdirectory(plant_sim/devices)  # the profiles' devices: no MuJoCo, so in every build
if(EXC_BUILD_PLANT)
  add_subdirectory(plant_sim)
endif()
add_subdirectory(sim)  # the scenario file: the controller's settings and the bench's; no plant needed
add_subdirectory(tools)  # the bench tools need the plant; the log and replay tools do not
if(EXC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
include(cmake/install.cmake)
