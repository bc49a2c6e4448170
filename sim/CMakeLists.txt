# sim: the simulated MBot (plant, sensors, faults, world).  Uses only core's
# public headers and calls core as the firmware loop would.
file(GLOB BOTLAB_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
if(BOTLAB_SIM_SOURCES)
  add_library(botlab_sim STATIC ${BOTLAB_SIM_SOURCES})
  target_include_directories(botlab_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(botlab_sim PUBLIC botlab_core)
  set_target_properties(botlab_sim PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  # -fno-math-errno: sqrt and friends inline (nothing here reads errno);
  # -ffp-contract=off: the same bits on every machine, as core (core/CMakeLists.txt).
  target_compile_options(botlab_sim PRIVATE -Wall -Wextra -Wpedantic -Werror -fno-math-errno -ffp-contract=off)

  # The speed benchmark (run by `make bench`, never by ctest).
  if(NOT SKBUILD AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_sim.c)
    add_executable(sim_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_sim.c)
    target_link_libraries(sim_bench PRIVATE botlab_sim)
    set_target_properties(sim_bench PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
    target_compile_options(sim_bench PRIVATE -Wall -Wextra -Wpedantic -Werror)
  endif()

  if(BOTLAB_BUILD_TESTS)
    file(GLOB BOTLAB_SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
    foreach(test_source ${BOTLAB_SIM_TESTS})
      get_filename_component(test_name ${test_source} NAME_WE)
      add_executable(sim_${test_name} ${test_source})
      target_include_directories(sim_${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/c)
      target_link_libraries(sim_${test_name} PRIVATE botlab_sim GTest::gtest GTest::gtest_main)
      gtest_discover_tests(sim_${test_name} TEST_PREFIX "sim.")
    endforeach()
  endif()
endif()
