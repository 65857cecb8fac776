# emotionctl's command-line behaviour, run as the real program.
add_executable(emotionctl_tests
  local_commands_test.cpp
  feedback_cli_test.cpp
  report_test.cpp
  opensense_cli_test.cpp
  mtmanager_cli_test.cpp
  author_cli_test.cpp
  reminder_test.cpp
)
target_link_libraries(emotionctl_tests PRIVATE emotionctl_lib emotion_catch_main emotion_test_support
                      emotion_warnings)
target_compile_definitions(emotionctl_tests PRIVATE EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>")
add_dependencies(emotionctl_tests emotionctl)
catch_discover_tests(emotionctl_tests TEST_PREFIX "emotionctl: " EXTRA_ARGS -w NoTests)
