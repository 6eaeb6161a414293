find_package(nlohmann_json 3 REQUIRED)

add_library(untangle_io
  src/document.cpp
  src/load.cpp
  src/load_mesh.cpp
  src/load_animation.cpp
  src/limits_extras.cpp
  src/save.cpp
  src/write_character.cpp
  src/writer.cpp
  src/files.cpp
  src/report.cpp
)
target_include_directories(untangle_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(untangle_io PUBLIC untangle_core PRIVATE nlohmann_json::nlohmann_json untangle_warnings)
if(UNTANGLE_TINYGLTF_FROM_HEADER)
  target_sources(untangle_io PRIVATE src/tinygltf_impl.cpp)
  set_source_files_properties(src/tinygltf_impl.cpp PROPERTIES INCLUDE_DIRECTORIES /usr/include/stb)
  target_link_libraries(untangle_io PRIVATE stb)  # Debian's libstb (image codecs tinygltf references)
else()
  find_package(TinyGLTF REQUIRED)
  target_link_libraries(untangle_io PRIVATE TinyGLTF::TinyGLTF)
endif()
target_sources(untangle_io PRIVATE src/policy_file.cpp)
