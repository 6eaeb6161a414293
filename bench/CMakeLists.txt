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

# The planner against OMPL (RRT-Connect + PathSimplifier) on the same scenarios, when libompl-dev
# is installed (UNTANGLE_WITH_PEERS=1 make setup). OMPL is a benchmark peer only.
option(UNTANGLE_WITH_OMPL "Benchmark OMPL as the planner's peer (needs libompl-dev)" ON)
find_package(ompl QUIET)
if(UNTANGLE_WITH_OMPL AND OMPL_FOUND)
  add_executable(ompl_bench ompl_bench.cpp)
  target_include_directories(ompl_bench SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
  # libompl itself: the other entries of OMPL_LIBRARIES (Boost, ODE) are its own link dependencies,
  # which Debian's libompl.so carries, and their -dev packages need not be installed.
  list(GET OMPL_LIBRARIES 0 untangle_ompl_library)
  target_link_libraries(ompl_bench PRIVATE untangle_collision untangle_io benchmark::benchmark untangle_warnings ${untangle_ompl_library})
  target_compile_definitions(ompl_bench PRIVATE UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endif()
