add_test(NAME cli_exit_codes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:retrotrack>)
set_tests_properties(cli_exit_codes PROPERTIES TIMEOUT 120)
