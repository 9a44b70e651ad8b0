# Fuzz targets (tools/fuzz.sh runs them; docs/fuzzing.md):
#   fuzz_candump_log     the candump -L parser and reader
#   fuzz_frame_codec     FrameCodec decode/encode and the E2E counter state machine, project DBC
#   fuzz_dbc             the DBC reader from text, and the codec on every DBC that binds one
#   fuzz_machine_params  the machine parameter file (parse_machine_params from text)
#   fuzz_scenario        the scenario files (parse_scenario from text, the project's machine)
#   fuzz_devices         the device profiles: the ECU's sides and the plant's devices on any frames
# Default (g++): each target with a standalone driver that replays its seed corpus (plus the
# project's live config files) and a few thousand deterministic mutations of it, under
# ASan/UBSan where the compiler has them; a ctest per target (fuzz_<name>_corpus).
# EXC_FUZZ=ON (clang, tools/fuzz.sh): the real libFuzzer binaries instead.
# The code under test is compiled into the targets with the sanitizers (and, for libFuzzer,
# coverage), not taken from the plain libraries; toml++ header-only for the same reason.
option(EXC_FUZZ "Build fuzz targets as libFuzzer binaries (clang: -fsanitize=fuzzer)" OFF)

if(EXC_FUZZ)
  set(exc_fuzz_cflags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  set(exc_fuzz_ldflags -fsanitize=fuzzer,address,undefined)
else()
  # float-cast-overflow: part of clang's "undefined", not of GCC's (a double beyond an integer
  # type is a finding of the libFuzzer build the corpus test must replay).
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined,float-cast-overflow")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined,float-cast-overflow")
  check_cxx_source_compiles("int main() { return 0; }" EXC_HAVE_ASAN_UBSAN_FCO)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(EXC_HAVE_ASAN_UBSAN_FCO)
    set(exc_fuzz_cflags -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer)
    set(exc_fuzz_ldflags -fsanitize=address,undefined,float-cast-overflow)
  endif()
endif()

# Sources of a library target, as absolute paths (the code under test follows the libraries).
function(exc_fuzz_sources out)
  set(all)
  foreach(lib ${ARGN})
    get_target_property(srcs ${lib} SOURCES)
    get_target_property(dir ${lib} SOURCE_DIR)
    foreach(s ${srcs})
      if(NOT IS_ABSOLUTE ${s})
        set(s ${dir}/${s})
      endif()
      if(s MATCHES "\\.cpp$")
        list(APPEND all ${s})
      endif()
    endforeach()
  endforeach()
  set(${out} ${all} PARENT_SCOPE)
endfunction()

# The protocol code (DBC reader, codec, candump -L), instrumented once for all targets.
exc_fuzz_sources(exc_fuzz_protocol_sources exc_protocol)
add_library(exc_fuzz_protocol OBJECT ${exc_fuzz_protocol_sources})
target_include_directories(exc_fuzz_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(exc_fuzz_protocol PRIVATE ${exc_fuzz_cflags})
exc_target_defaults(exc_fuzz_protocol)

# The configuration code: the machine file and scenario readers and the firmware they use.
exc_fuzz_sources(exc_fuzz_config_sources exc_machine_params exc_scenario exc_job exc_firmware)
add_library(exc_fuzz_config OBJECT ${exc_fuzz_config_sources})
foreach(lib exc_machine_params exc_machine_params_types exc_scenario exc_job exc_firmware)
  get_target_property(inc ${lib} INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(exc_fuzz_config PUBLIC ${inc})
endforeach()
target_link_libraries(exc_fuzz_config PUBLIC Eigen3::Eigen)
# toml++ compiled in here (header-only) with its internal assertions off, as in the programs
# (Debian's release-built library; the ECU's header-only release build): invalid documents break
# some of them (a table header "[ #", a value cut short), where the shipped parser goes on to
# report its error. A Debug build would abort there instead, so ASan and UBSan would stop at the
# assertion rather than check what ships.
target_compile_definitions(exc_fuzz_config PUBLIC TOML_HEADER_ONLY=1)
target_compile_options(exc_fuzz_config PUBLIC -include ${CMAKE_CURRENT_SOURCE_DIR}/toml_assertions_off.hpp)
target_compile_options(exc_fuzz_config PRIVATE ${exc_fuzz_cflags})
exc_target_defaults(exc_fuzz_config)

# exc_fuzz_target(NAME SOURCE file OBJECTS libs... CORPUS dir [DICT file] [INPUTS paths...])
#   INPUTS: live files or directories of the project the corpus test replays too (the real
#   config files, so that the test follows them as they change); DICT: the tokens the driver's
#   mutations insert (without it, the candump -L ones it has built in).
function(exc_fuzz_target name)
  cmake_parse_arguments(FT "" "SOURCE;CORPUS;DICT" "OBJECTS;INPUTS" ${ARGN})
  set(target fuzz_${name})
  if(EXC_FUZZ)
    add_executable(${target} ${FT_SOURCE})
  else()
    add_executable(${target} ${FT_SOURCE} fuzz_driver_main.cpp)
  endif()
  target_link_libraries(${target} PRIVATE ${FT_OBJECTS})
  target_compile_options(${target} PRIVATE ${exc_fuzz_cflags})
  target_link_options(${target} PRIVATE ${exc_fuzz_ldflags})
  exc_target_defaults(${target})
  if(NOT EXC_FUZZ)
    set(dict_args)
    if(FT_DICT)
      set(dict_args --dict ${CMAKE_CURRENT_SOURCE_DIR}/${FT_DICT})
    endif()
    add_test(NAME ${target}_corpus
             COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/${FT_CORPUS} ${FT_INPUTS} --mutations 5000 --seed 1 ${dict_args})
    set_tests_properties(${target}_corpus PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "ran without a broken invariant")
  endif()
endfunction()

exc_fuzz_target(candump_log SOURCE fuzz_candump_log.cpp OBJECTS exc_fuzz_protocol CORPUS corpus_candump)
exc_fuzz_target(frame_codec SOURCE fuzz_frame_codec.cpp OBJECTS exc_fuzz_protocol CORPUS corpus_frame_codec
                DICT frame_codec.dict)
exc_fuzz_target(dbc SOURCE fuzz_dbc.cpp OBJECTS exc_fuzz_protocol CORPUS corpus_dbc DICT dbc.dict
                INPUTS ${PROJECT_SOURCE_DIR}/config/excavator.dbc)
exc_fuzz_target(machine_params SOURCE fuzz_machine_params.cpp OBJECTS exc_fuzz_config CORPUS corpus_machine_params
                DICT toml.dict INPUTS ${PROJECT_SOURCE_DIR}/config/machine.toml)
exc_fuzz_target(scenario SOURCE fuzz_scenario.cpp OBJECTS exc_fuzz_config CORPUS corpus_scenario DICT toml.dict
                INPUTS ${PROJECT_SOURCE_DIR}/scenarios)

# The device profiles' two sides (CANopen CiA 406, J1939 valves); the plant's devices need no MuJoCo.
if(TARGET exc_plant_devices)
  exc_fuzz_sources(exc_fuzz_devices_sources exc_devices exc_plant_devices)
  add_library(exc_fuzz_devices OBJECT ${exc_fuzz_devices_sources})
  target_include_directories(exc_fuzz_devices PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(exc_fuzz_devices PRIVATE ${exc_fuzz_cflags})
  exc_target_defaults(exc_fuzz_devices)
  exc_fuzz_target(devices SOURCE fuzz_devices.cpp OBJECTS exc_fuzz_devices exc_fuzz_protocol CORPUS corpus_devices)
endif()

# The findings as unit tests on the plain libraries (the default build's GoogleTest suite).
if(NOT EXC_FUZZ)
  exc_test(test_fuzz_findings test_fuzz_findings.cpp)
  target_link_libraries(test_fuzz_findings PRIVATE exc_protocol exc_scenario exc_machine_params)
endif()
