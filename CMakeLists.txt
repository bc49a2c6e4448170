cmake_minimum_required(VERSION 3.20)
project(botlab VERSION 0.1.0 LANGUAGES C CXX)

# The C tests (GoogleTest, ctest) build unless we are inside the Python wheel build.
if(SKBUILD)
  set(_botlab_tests_default OFF)
else()
  set(_botlab_tests_default ON)
endif()
option(BOTLAB_BUILD_TESTS "Build the C/C++ unit tests" ${_botlab_tests_default})
# A separate build (make test: build/asan) of core, sim and their tests under
# ASan + UBSan; -fno-sanitize-recover makes any UB report fail its test
# instead of printing and carrying on.
option(BOTLAB_SANITIZE "Build with -fsanitize=address,undefined" OFF)

set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

if(BOTLAB_SANITIZE)
  # float-cast-overflow: GCC leaves it out of "undefined", yet a float to int
  # conversion out of range (a count, a tick number) is undefined behaviour.
  set(BOTLAB_SANITIZE_FLAGS -fsanitize=address,undefined,float-cast-overflow
      -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${BOTLAB_SANITIZE_FLAGS})
  add_link_options(${BOTLAB_SANITIZE_FLAGS})
endif()

if(BOTLAB_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(core)
add_subdirectory(sim)

if(SKBUILD)
  add_subdirectory(src/botlab/_ext)
  add_subdirectory(lcmtypes)
endif()
