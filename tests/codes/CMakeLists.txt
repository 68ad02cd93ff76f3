retrotrack_add_test(codes_dot4_test SRCS dot4_test.cc DEPS retrotrack_codes)
