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

# Warnings apply to our targets only (third-party headers are included as SYSTEM).
add_library(untangle_warnings INTERFACE)
target_compile_options(untangle_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${UNTANGLE_WERROR}>:-Werror>)

find_package(glm REQUIRED)

add_subdirectory(core)

if(UNTANGLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(UNTANGLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
