find_package(benchmark REQUIRED)

add_executable(sampling_bench sampling_bench.cpp)
target_link_libraries(sampling_bench PRIVATE untangle_core benchmark::benchmark untangle_warnings)
