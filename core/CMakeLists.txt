add_library(untangle_core
  src/skeleton.cpp
  src/pose.cpp
  src/joint_limits.cpp
  src/clip.cpp
  src/mesh.cpp
  src/character.cpp
  src/collision.cpp
  src/planner.cpp
  src/motion_quality.cpp
  src/repair.cpp
  src/detect.cpp
  src/posed_geometry.cpp
  src/humanoid_scenarios.cpp
  src/humanoid.cpp
)
target_include_directories(untangle_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(untangle_core PUBLIC glm::glm PRIVATE untangle_warnings)
