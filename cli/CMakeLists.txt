find_package(CLI11 REQUIRED)

find_package(nlohmann_json 3 REQUIRED)
# oneTBB runs the clips of a batch in parallel (cli/batch.h); Embree already depends on it.
find_package(TBB REQUIRED)

add_executable(untangle main.cpp common.cpp info.cpp humanoid.cpp check.cpp solve.cpp repair.cpp batch.cpp batch_output.cpp demo.cpp sheet.cpp policy.cpp bench.cpp)
target_link_libraries(untangle PRIVATE untangle_render untangle_collision untangle_io untangle_core CLI11::CLI11
  nlohmann_json::nlohmann_json TBB::tbb untangle_warnings)
target_compile_definitions(untangle PRIVATE UNTANGLE_VERSION="${PROJECT_VERSION}")
