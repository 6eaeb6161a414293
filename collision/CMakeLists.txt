find_package(embree 3 REQUIRED)
find_package(OpenMesh REQUIRED)
# oneTBB spreads the rest-pose test of a setup's limb pairs, and a learned policy's poses, over the
# cores; Embree already depends on it.
find_package(TBB REQUIRED)

add_library(untangle_collision
  src/setup.cpp
  src/posed_meshes.cpp
  src/triangle_test.cpp
  src/exact_pair.cpp
  src/reference_backend.cpp
  src/mesh_backend.cpp
  src/capsule_backend.cpp
  src/subdivide.cpp
)
target_include_directories(untangle_collision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(untangle_collision PUBLIC untangle_core PRIVATE embree OpenMeshCore OpenMeshTools TBB::tbb untangle_warnings)
target_sources(untangle_collision PRIVATE src/policy.cpp)
find_package(Threads REQUIRED)
target_link_libraries(untangle_collision PRIVATE Threads::Threads)
