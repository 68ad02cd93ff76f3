retrotrack_add_test(core_camera_test SRCS camera_test.cc DEPS retrotrack_core opencv_core opencv_calib3d Ceres::ceres)
retrotrack_add_test(core_rigid_test SRCS rigid_test.cc DEPS retrotrack_core)
retrotrack_add_test(core_io_test SRCS io_test.cc DEPS retrotrack_core)
retrotrack_add_test(core_thread_pool_test SRCS thread_pool_test.cc DEPS retrotrack_core)
