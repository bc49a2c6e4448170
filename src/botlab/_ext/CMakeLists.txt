# The private compiled extension botlab._core: one module, one file per layer.
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)
file(GLOB BOTLAB_EXT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
nanobind_add_module(_core NB_STATIC ${BOTLAB_EXT_SOURCES})
target_link_libraries(_core PRIVATE botlab_core)
if(TARGET botlab_sim AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bind_sim.cpp)
  target_link_libraries(_core PRIVATE botlab_sim)
  target_compile_definitions(_core PRIVATE BOTLAB_HAVE_SIM=1)
endif()
install(TARGETS _core LIBRARY DESTINATION botlab COMPONENT python)

# Type stubs made from the bindings themselves (nanobind's stubgen imports the
# built module): attributes, defaults and docstrings of every bound C row, so
# an editor or mypy sees the field tables without a copy written by hand.
nanobind_add_stub(_core_stub
  MODULE _core
  OUTPUT _core.pyi
  PYTHON_PATH $<TARGET_FILE_DIR:_core>
  DEPENDS _core)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION botlab COMPONENT python)
