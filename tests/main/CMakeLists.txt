add_library(retrotrack_test_main STATIC test_main.cc)
target_link_libraries(retrotrack_test_main PUBLIC GTest::gtest Threads::Threads)
target_include_directories(retrotrack_test_main PUBLIC ${PROJECT_SOURCE_DIR})
