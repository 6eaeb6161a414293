find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per concept; each becomes its own executable so a failure names the concept.
function(untangle_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} untangle_core GTest::gtest_main untangle_warnings)
  target_compile_definitions(${name} PRIVATE
    UNTANGLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    UNTANGLE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    UNTANGLE_CLI="$<TARGET_FILE:untangle>")
  add_dependencies(${name} untangle)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

untangle_test(skeleton_test untangle_core)
untangle_test(pose_test untangle_core)
untangle_test(clip_test untangle_core)
untangle_test(joint_limits_test untangle_core)
untangle_test(humanoid_test untangle_core)

find_package(nlohmann_json 3 REQUIRED)
untangle_test(gltf_models_test untangle_io)
untangle_test(gltf_roundtrip_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(gltf_bad_input_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(humanoid_files_test untangle_io)
untangle_test(triangle_test_test untangle_collision)
untangle_test(scenarios_check_test nlohmann_json::nlohmann_json)
untangle_test(cross_validation_test untangle_collision untangle_io TBB::tbb)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
untangle_test(mesh_backend_test untangle_collision Threads::Threads TBB::tbb)
untangle_test(real_animations_check_test untangle_collision untangle_io)
untangle_test(solve_scenarios_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(humanoid_scenarios_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(sheet_test untangle_render TBB::tbb)
untangle_test(posed_geometry_test untangle_core untangle_collision)
untangle_test(output_files_test untangle_io Threads::Threads)
untangle_test(cli_bad_input_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(motion_quality_test untangle_io)
untangle_test(batch_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(policy_test untangle_io nlohmann_json::nlohmann_json)
untangle_test(repair_test untangle_collision untangle_io)
untangle_test(planner_test untangle_collision untangle_io)
untangle_test(bench_command_test nlohmann_json::nlohmann_json)

# The Blender add-on in Debian's Blender, headless (tests/blender/test_addon.py); skipped with a
# message where Blender is not installed (scripts/setup.sh installs it).
find_program(UNTANGLE_BLENDER blender)
if(UNTANGLE_BLENDER)
  add_test(NAME blender_addon
           COMMAND ${UNTANGLE_BLENDER} -b --factory-startup --python-exit-code 1
                   --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon.py --
                   --addon ${UNTANGLE_ADDON_ZIP} --untangle $<TARGET_FILE:untangle> --shared ${PROJECT_SOURCE_DIR}/../shared)
  # Blender's user folders inside the build: the test installs the add-on there, not in ~/.config.
  set_tests_properties(blender_addon PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:" ENVIRONMENT
    "BLENDER_USER_SCRIPTS=${CMAKE_CURRENT_BINARY_DIR}/blender-user/scripts;BLENDER_USER_CONFIG=${CMAKE_CURRENT_BINARY_DIR}/blender-user/config")
else()
  add_test(NAME blender_addon COMMAND ${CMAKE_COMMAND} -E echo "skipped: Blender is not installed (apt-get install blender python3-numpy)")
  set_tests_properties(blender_addon PROPERTIES SKIP_REGULAR_EXPRESSION "skipped:")
endif()
