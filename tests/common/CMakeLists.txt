add_executable(common_tests
  quat_test.cpp
  skeleton_test.cpp
  calibration_test.cpp
  take_test.cpp
  take_file_test.cpp
  take_csv_test.cpp
  take_bvh_test.cpp
  bvh_import_test.cpp
  real_motion_test.cpp
  routine_test.cpp
  gate_test.cpp
  playback_test.cpp
  feedback_test.cpp
  feedback_options_test.cpp
  smoothness_test.cpp
  synthetic_test.cpp
  dtw_test.cpp
  json_test.cpp
  token_file_test.cpp
  filter_test.cpp
  joint_angles_test.cpp
  coach_live_test.cpp
)
target_link_libraries(common_tests PRIVATE emotion_common emotion_catch_main emotion_test_support
                      emotion_warnings)
catch_discover_tests(common_tests TEST_PREFIX "common: " EXTRA_ARGS -w NoTests)
