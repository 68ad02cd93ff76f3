retrotrack_add_test(track_frame_tracker_test SRCS frame_tracker_test.cc
                    DEPS retrotrack_track retrotrack_sim)
retrotrack_add_test(track_command_test SRCS track_command_test.cc DEPS retrotrack_commands)
