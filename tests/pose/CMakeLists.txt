retrotrack_add_test(pose_test SRCS pose_test.cc DEPS retrotrack_pose)
