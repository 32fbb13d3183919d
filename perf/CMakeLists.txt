# benchmarks
# accuracy_probe: one accuracy measurement and its cost, run over a grid by perf/accuracy_cost
add_executable(accuracy_probe accuracy_probe.cpp)
target_link_libraries(accuracy_probe PRIVATE bagnold_core)
