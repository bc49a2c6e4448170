# The MBot's LCM message types (package mbot_lcm_msgs), one .lcm file per type as the
# MBot's own mbot_lcm_base keeps them.  The wheel build turns them into Python with the
# lcm-gen that the pinned `lcm` wheel ships, so the encoding (field order, types and so
# the fingerprints) is LCM's own, not a copy of it.
#
# The generated package installs as top-level `mbot_lcm_msgs`, the import name it has on
# a real MBot: lcm-gen's output imports its package absolutely (`import mbot_lcm_msgs`),
# and MBot programs run against botlab (the simulator served on an LCM bus) import the
# same name.  Where an MBot's own copy is installed too, Python finds whichever comes
# first on sys.path; both encode the same bytes.  botlab code reaches the types through
# botlab.mbot.lcmtypes.
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter)

# lcm-gen is the binary inside the lcm package (lcm.LCM_BIN_DIR), found through the
# interpreter that runs the build: that works with and without pip's build isolation,
# where the console script beside the interpreter may not exist.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import lcm, os; print(os.path.realpath(os.path.join(lcm.LCM_BIN_DIR, 'lcm-gen')))"
  OUTPUT_VARIABLE BOTLAB_LCM_GEN
  OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_VARIABLE _botlab_lcm_error
  RESULT_VARIABLE _botlab_lcm_result)
if(NOT _botlab_lcm_result EQUAL 0 OR NOT EXISTS "${BOTLAB_LCM_GEN}")
  message(FATAL_ERROR
    "lcm-gen not found: the Python package lcm (pinned in pyproject.toml) must be "
    "installed for ${Python_EXECUTABLE} to build botlab's LCM types "
    "(pip install lcm==1.5.3). ${_botlab_lcm_error}")
endif()
message(STATUS "lcm-gen: ${BOTLAB_LCM_GEN}")

file(GLOB BOTLAB_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/python)
set(_pkg_dir ${_gen_dir}/mbot_lcm_msgs)
set(_outputs ${_pkg_dir}/__init__.py)
foreach(_lcm IN LISTS BOTLAB_LCM_FILES)
  get_filename_component(_type ${_lcm} NAME_WE)
  list(APPEND _outputs ${_pkg_dir}/${_type}.py)
endforeach()

# The package folder is made anew each time: lcm-gen adds to an existing __init__.py,
# so a type removed from lcmtypes/ would otherwise stay imported.
add_custom_command(
  OUTPUT ${_outputs}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_pkg_dir}
  COMMAND ${BOTLAB_LCM_GEN} --python --ppath ${_gen_dir} ${BOTLAB_LCM_FILES}
  DEPENDS ${BOTLAB_LCM_FILES}
  COMMENT "lcm-gen: Python types of mbot_lcm_msgs"
  VERBATIM)
add_custom_target(botlab_lcmtypes ALL DEPENDS ${_outputs})

install(FILES ${_outputs} DESTINATION mbot_lcm_msgs COMPONENT python)
