add_test(NAME cli_exit_codes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:retrotrack>)
set_tests_properties(cli_exit_codes PROPERTIES TIMEOUT 120)

# `retrotrack run` end to end on a small simulated pair of runs, and through
# faults.
retrotrack_add_test(apps_run_command_test SRCS run_command_test.cc
                    DEPS retrotrack_commands)
set_tests_properties(apps_run_command_test PROPERTIES TIMEOUT 600)

# Issue 15's catalogue of malformed inputs: every command and every format of
# docs/FORMATS.md given small broken files (141 cases after 17 controls);
# each must end with exit 1 or 2 and one line naming the file and the field.
# read_spec_file reads one file through its format's reader, for the formats
# no command reads (truth, TCP report, network check, TUM) and most faults
# of the others. 4.8 s on two idle cores (42 s when retrotrack loaded
# OpenImageIO's 270 libraries at every start).
add_executable(read_spec_file read_spec_file.cc)
target_link_libraries(read_spec_file PRIVATE retrotrack_cli retrotrack_read_format)
add_test(NAME apps_malformed_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/malformed_inputs.sh
                 $<TARGET_FILE:retrotrack> $<TARGET_FILE:read_spec_file>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(apps_malformed_inputs PROPERTIES TIMEOUT 300)

# OneLine: messages stay one line of UTF-8.
retrotrack_add_test(apps_command_test SRCS command_test.cc DEPS retrotrack_cli)

# Interrupted and disk-full commands leave no file that looks complete.
add_test(NAME apps_outputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/outputs_test.sh $<TARGET_FILE:retrotrack>)
set_tests_properties(apps_outputs PROPERTIES TIMEOUT 300)

# Issue 16: help texts, logs, loud failures, safe simulate, provenance and
# `cmake --install`, on a small simulated probing run.
add_test(NAME apps_first_hour
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/first_hour_test.sh
                 $<TARGET_FILE:retrotrack> ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(apps_first_hour PROPERTIES TIMEOUT 300)
