retrotrack_add_library(retrotrack_image
  SRCS
    image.cc
  DEPS
    retrotrack_core
    TIFF::TIFF
    PNG::PNG
    ${CMAKE_DL_LIBS}
)

# OpenImageIO's reader, for the formats that are neither PNG nor TIFF, as a
# module that ReadImage loads only when it meets one (oiio_plugin.h).
include(GNUInstallDirs)
add_library(retrotrack_oiio MODULE oiio_plugin.cc)
target_include_directories(retrotrack_oiio PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(retrotrack_oiio PRIVATE OpenImageIO::OpenImageIO)
set_target_properties(retrotrack_oiio PROPERTIES
  PREFIX "lib"
  CXX_VISIBILITY_PRESET hidden
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/retrotrack)
add_dependencies(retrotrack_image retrotrack_oiio)
target_compile_definitions(retrotrack_image PRIVATE
  RETROTRACK_PLUGIN_BUILD_DIR="${CMAKE_BINARY_DIR}/lib/retrotrack"
  RETROTRACK_PLUGIN_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/retrotrack")
install(TARGETS retrotrack_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/retrotrack)
