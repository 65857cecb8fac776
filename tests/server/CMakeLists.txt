# The session server's integration tests: the real server (in-process on port 0, or the
# emotion-server program as a child process), a real SQLite file, real gRPC clients.
add_executable(server_tests
  server_fixture.cpp
  test_agent.cpp
  test_watcher.cpp
  live_flow_test.cpp
  roles_test.cpp
  bad_input_test.cpp
  durability_test.cpp
  storage_test.cpp
  accounts_test.cpp
  watcher_test.cpp
  emotionctl_test.cpp
  streams_test.cpp
  routine_cache_test.cpp
  writer_test.cpp
  finish_test.cpp
  channels_test.cpp
  storage_fault_test.cpp
  revocation_test.cpp
  limits_test.cpp
  transport_test.cpp
  playback_cursor_test.cpp
  live_session_test.cpp
  session_hub_test.cpp
  batching_test.cpp
)
# The coach's test helpers (the built-in routine, a simulated live player).
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_link_libraries(server_tests PRIVATE emotion_server_lib emotion_client emotion_catch_main
                      emotion_test_support emotion_test_server emotion_warnings)
target_compile_definitions(server_tests PRIVATE
  EMOTION_SERVER_PATH="$<TARGET_FILE:emotion-server>"
  EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>"
  EMOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_tests emotion-server emotionctl)
catch_discover_tests(server_tests TEST_PREFIX "server: " EXTRA_ARGS -w NoTests)
