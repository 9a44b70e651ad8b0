# The benchmarks (tools/benchmarks/): the dynamic-Eigen reference law computes what the
# firmware's fixed-size law computes, so that the speed ratio compares the same work.
exc_test(test_dynamic_law test_dynamic_law.cpp)
target_link_libraries(test_dynamic_law PRIVATE exc_benchmark_reference)

# The replay benchmark (tools/benchmarks/replay_speed.sh), once and short, so it cannot rot.
add_test(NAME replay_speed_runs_once
         COMMAND bash ${PROJECT_SOURCE_DIR}/tools/benchmarks/replay_speed.sh --bin ${CMAKE_BINARY_DIR}/bin --seconds 2 --runs 1)

# The benchmark history (tools/benchmarks/report.py --history): rows appended, plot, refusals.
add_test(NAME benchmarks_history_appends_and_refuses COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_history.py)
