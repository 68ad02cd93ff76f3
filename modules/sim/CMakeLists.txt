retrotrack_add_library(retrotrack_sim
  SRCS
    cell.cc
    motion.cc
    render.cc
    target_field.cc
    simulate.cc
  DEPS
    retrotrack_core
    retrotrack_image
    Threads::Threads  # std::mutex of the renderer's quadrature cache
)

# calib/*.json compiled in as the default objects, so the simulator and the
# files users print from are one and the same.
file(READ ${PROJECT_SOURCE_DIR}/calib/cube.json RETROTRACK_CUBE_JSON)
file(READ ${PROJECT_SOURCE_DIR}/calib/artefact.json RETROTRACK_ARTEFACT_JSON)
configure_file(default_objects.h.in ${CMAKE_BINARY_DIR}/generated/modules/sim/default_objects.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/calib/cube.json ${PROJECT_SOURCE_DIR}/calib/artefact.json)

# Simulated probing pose logs (the TCP tests and bench): the sim's motions
# with modules/tcp's tracking noise, so only what probes links the TCP module.
retrotrack_add_library(retrotrack_sim_probing
  SRCS probing.cc
  DEPS retrotrack_sim retrotrack_tcp)
