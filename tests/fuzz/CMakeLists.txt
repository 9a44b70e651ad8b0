# Fuzz target for the candump -L parser and reader (tests/fuzz/fuzz_candump_log.cpp).
# Default (g++): the target with a standalone driver that replays the seed corpus and a few
# thousand deterministic mutations of it, under ASan/UBSan where the compiler has them; a ctest.
# EXC_FUZZ=ON (clang, tools/fuzz.sh): the real libFuzzer binary instead.
option(EXC_FUZZ "Build fuzz targets as libFuzzer binaries (clang: -fsanitize=fuzzer)" OFF)

set(fuzz_sources fuzz_candump_log.cpp ${PROJECT_SOURCE_DIR}/protocol/candump_log.cpp)
if(EXC_FUZZ)
  add_executable(fuzz_candump_log ${fuzz_sources})
  target_compile_options(fuzz_candump_log PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_candump_log PRIVATE -fsanitize=fuzzer,address,undefined)
else()
  add_executable(fuzz_candump_log ${fuzz_sources} fuzz_driver_main.cpp)
  # The parser compiled into the target with the sanitizers (not the plain exc_protocol).
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined")
  set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined")
  check_cxx_source_compiles("int main() { return 0; }" EXC_HAVE_ASAN_UBSAN)
  unset(CMAKE_REQUIRED_FLAGS)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(EXC_HAVE_ASAN_UBSAN)
    target_compile_options(fuzz_candump_log PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(fuzz_candump_log PRIVATE -fsanitize=address,undefined)
  endif()
  add_test(NAME fuzz_candump_log_corpus
           COMMAND fuzz_candump_log ${CMAKE_CURRENT_SOURCE_DIR}/corpus_candump --mutations 5000 --seed 1)
  set_tests_properties(fuzz_candump_log_corpus PROPERTIES TIMEOUT 300
                       PASS_REGULAR_EXPRESSION "ran without a broken invariant")
endif()
target_include_directories(fuzz_candump_log PRIVATE ${PROJECT_SOURCE_DIR}/protocol)
exc_target_defaults(fuzz_candump_log)
