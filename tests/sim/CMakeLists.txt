retrotrack_add_test(sim_render_test SRCS render_test.cc DEPS retrotrack_sim)
retrotrack_add_test(sim_motion_test SRCS motion_test.cc DEPS retrotrack_sim)
