retrotrack_add_test(bundle_camera_init_test SRCS camera_init_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_camera_graph_test SRCS camera_graph_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_adjust_test SRCS adjust_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_calibrate_test SRCS calibrate_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_calibrate_command_test SRCS calibrate_command_test.cc
                    DEPS retrotrack_commands opencv_core)
retrotrack_add_test(bundle_covariance_test SRCS covariance_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_recalibrate_test SRCS recalibrate_test.cc
                    DEPS retrotrack_bundle retrotrack_sim)
retrotrack_add_test(bundle_recalibrate_command_test SRCS recalibrate_command_test.cc
                    DEPS retrotrack_commands)
