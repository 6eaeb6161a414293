find_package(benchmark REQUIRED)

add_executable(sampling_bench sampling_bench.cpp)
target_link_libraries(sampling_bench PRIVATE untangle_core benchmark::benchmark untangle_warnings)

# Detection: every backend, and FCL as the peer when libfcl-dev is installed.
option(UNTANGLE_WITH_FCL "Benchmark FCL as a peer (needs libfcl-dev)" ON)
find_package(fcl QUIET)
add_executable(detection_bench detection_bench.cpp)
target_link_libraries(detection_bench PRIVATE untangle_collision untangle_io benchmark::benchmark untangle_warnings)
target_compile_definitions(detection_bench PRIVATE UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
if(UNTANGLE_WITH_FCL AND fcl_FOUND)
  target_sources(detection_bench PRIVATE fcl_backend.cpp)
  target_link_libraries(detection_bench PRIVATE fcl)
  target_compile_definitions(detection_bench PRIVATE UNTANGLE_WITH_FCL)
endif()

add_executable(planner_bench planner_bench.cpp)
target_link_libraries(planner_bench PRIVATE untangle_render untangle_collision untangle_io benchmark::benchmark untangle_warnings)
target_compile_definitions(planner_bench PRIVATE UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")

# Batch throughput of the real command (cli/batch.h): clips per second on 1 and 2 threads.
add_executable(batch_bench batch_bench.cpp)
target_link_libraries(batch_bench PRIVATE benchmark::benchmark untangle_warnings)
target_compile_definitions(batch_bench PRIVATE UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  UNTANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" UNTANGLE_CLI="$<TARGET_FILE:untangle>")
add_dependencies(batch_bench untangle)

# Repair time per colliding clip of the shared models, with each model's learned policy.
add_executable(repair_bench repair_bench.cpp)
target_link_libraries(repair_bench PRIVATE untangle_collision untangle_io benchmark::benchmark untangle_warnings)
target_compile_definitions(repair_bench PRIVATE UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
