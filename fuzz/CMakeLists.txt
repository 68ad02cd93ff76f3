# Fuzz targets, one per reader of docs/FORMATS.md (issue 15), from one
# source. With -DRETROTRACK_FUZZ=ON (clang; scripts/fuzz) they are libFuzzer
# executables; otherwise each gets a main that replays files, and ctest
# replays the seed corpus (testdata/formats) and every input kept from a
# finding (testdata/fuzz/READER) through it.
# The readers driven by name, shared with tests/apps/read_spec_file.
add_library(retrotrack_read_format STATIC read_format.cc)
target_include_directories(retrotrack_read_format PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(retrotrack_read_format PUBLIC retrotrack_core)

file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/readers.txt reader_lines REGEX "^[a-z]")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS readers.txt)
foreach(line ${reader_lines})
  string(REGEX REPLACE " +" ";" parts "${line}")
  list(GET parts 0 reader)
  list(GET parts 1 extension)
  list(GET parts 2 seeds)
  add_executable(fuzz_${reader} reader_fuzzer.cc)
  target_compile_definitions(fuzz_${reader} PRIVATE
    RETROTRACK_FUZZ_READER="${reader}" RETROTRACK_FUZZ_EXTENSION="${extension}")
  target_link_libraries(fuzz_${reader} PRIVATE retrotrack_read_format retrotrack_image)
  if(RETROTRACK_FUZZ)
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(fuzz_${reader} PRIVATE replay_main.cc)
    file(GLOB seed_files ${PROJECT_SOURCE_DIR}/testdata/formats/${seeds})
    set(kept ${PROJECT_SOURCE_DIR}/testdata/fuzz/${reader})
    if(EXISTS ${kept})
      list(APPEND seed_files ${kept})
    endif()
    add_test(NAME fuzz_replay_${reader} COMMAND fuzz_${reader} ${seed_files})
    set_tests_properties(fuzz_replay_${reader} PROPERTIES TIMEOUT 60)
  endif()
endforeach()
