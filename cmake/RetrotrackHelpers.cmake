# retrotrack_add_library(NAME SRCS a.cc b.cc DEPS other_lib ...)
# One library per module folder. Public headers are included as
# "modules/<name>/<file>.h" from the repository root.
function(retrotrack_add_library NAME)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_library(${NAME} STATIC ${ARG_SRCS})
  target_include_directories(${NAME} PUBLIC ${PROJECT_SOURCE_DIR}
                                            ${CMAKE_BINARY_DIR}/generated)
  target_link_libraries(${NAME} PUBLIC ${ARG_DEPS})
endfunction()

# retrotrack_add_test(NAME SRCS a_test.cc DEPS lib ...)
# A gtest binary linked with the seeded test main (tests/main).
function(retrotrack_add_test NAME)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_executable(${NAME} ${ARG_SRCS})
  target_link_libraries(${NAME} PRIVATE retrotrack_test_main ${ARG_DEPS})
  target_compile_definitions(${NAME} PRIVATE
    RETROTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RETROTRACK_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_test(NAME ${NAME} COMMAND ${NAME})
  set_tests_properties(${NAME} PROPERTIES TIMEOUT 300)
endfunction()
