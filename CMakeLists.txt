cmake_minimum_required(VERSION 3.20)
project(untangle VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(UNTANGLE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(UNTANGLE_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(UNTANGLE_WERROR "Treat warnings in our code as errors" OFF)
option(UNTANGLE_BUILD_FUZZ "Build the libFuzzer loader target (clang)" OFF)
option(UNTANGLE_TINYGLTF_FROM_HEADER "Compile tinygltf from its header (sanitizer builds)" OFF)
option(UNTANGLE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(UNTANGLE_BUILD_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for every library the target uses
endif()
if(UNTANGLE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings apply to our targets only (third-party headers are included as SYSTEM).
add_library(untangle_warnings INTERFACE)
# -Wno-restrict: GCC 12 reports std::string concatenation falsely (GCC bug 105329).
target_compile_options(untangle_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict> $<$<BOOL:${UNTANGLE_WERROR}>:-Werror>)

find_package(glm REQUIRED)

add_subdirectory(core)
add_subdirectory(collision)
add_subdirectory(io)
add_subdirectory(render)
add_subdirectory(cli)
add_subdirectory(blender)

if(UNTANGLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UNTANGLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(UNTANGLE_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
