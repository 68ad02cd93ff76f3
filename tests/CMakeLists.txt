add_subdirectory(core)
add_subdirectory(codes)
add_subdirectory(sim)
add_subdirectory(acceptance)
