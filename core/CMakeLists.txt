# core: the robot's firmware logic.  Portable C11, no heap, no OS, no clock,
# single-precision maths only.
file(GLOB BOTLAB_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
add_library(botlab_core STATIC ${BOTLAB_CORE_SOURCES})
target_include_directories(botlab_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(botlab_core PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
# Warnings are errors, float never silently becomes double (docs/architecture.md).
# -fno-math-errno lets sqrtf and friends inline, as on the M0+.  -ffp-contract=off:
# no a*b+c fused into one FMA where the CPU has one (aarch64, or clang's default), so
# the results are the same bits on every machine (docs/architecture.md, "The guard").
target_compile_options(botlab_core PRIVATE
  -Wall -Wextra -Wpedantic -Wdouble-promotion -Werror -fno-math-errno -ffp-contract=off)
find_library(BOTLAB_LIBM m)
if(BOTLAB_LIBM)
  target_link_libraries(botlab_core PUBLIC ${BOTLAB_LIBM})
endif()

if(BOTLAB_BUILD_TESTS)
  file(GLOB BOTLAB_CORE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
  foreach(test_source ${BOTLAB_CORE_TESTS})
    get_filename_component(test_name ${test_source} NAME_WE)
    add_executable(core_${test_name} ${test_source})
    target_include_directories(core_${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/c)
    target_link_libraries(core_${test_name} PRIVATE botlab_core GTest::gtest GTest::gtest_main)
    target_compile_options(core_${test_name} PRIVATE -Wall -Wextra)
    gtest_discover_tests(core_${test_name} TEST_PREFIX "core.")
  endforeach()
  # The firmware must fit a Cortex-M0+ without an FPU or an allocator: the
  # object files may reference no heap, no stdio and no double-precision libm.
  add_test(NAME core.symbols
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIBRARY=$<TARGET_FILE:botlab_core>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_symbols.cmake)
endif()
