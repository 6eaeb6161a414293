# The loader fuzz target (UNTANGLE_BUILD_FUZZ=ON, clang only; see `make fuzz`).
add_executable(gltf_load_fuzzer gltf_load_fuzzer.cpp)
target_link_libraries(gltf_load_fuzzer PRIVATE untangle_io untangle_warnings)
target_link_options(gltf_load_fuzzer PRIVATE -fsanitize=fuzzer)
target_compile_options(gltf_load_fuzzer PRIVATE -fsanitize=fuzzer)
