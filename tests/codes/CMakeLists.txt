retrotrack_add_test(codes_dot4_test SRCS dot4_test.cc DEPS retrotrack_codes)
retrotrack_add_test(codes_codebook_test SRCS codebook_test.cc DEPS retrotrack_codes)
# Tiles read by AprilTag, and objects named from them (naming).
retrotrack_add_test(codes_apriltag_tile_test SRCS apriltag_tile_test.cc DEPS retrotrack_naming retrotrack_detect)

retrotrack_add_test(codes_targets_command_test SRCS targets_command_test.cc DEPS retrotrack_commands)
