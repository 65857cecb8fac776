# The session server's integration tests: the real server (in-process on port 0, or the
# emotion-server program as a child process), a real database, real gRPC clients. They run twice:
# on an SQLite file ("server: ...") and on PostgreSQL ("server-pg: ...", a database of their own
# in a cluster that the postgres fixture starts for the run and removes after it;
# tests/support/postgres.sh). Tests tagged [sqlite] or [postgres] check one engine's own ways and
# run only against it.
# The real server for a test and a test agent, shared with the portal's and the client's tests
# (built once).
add_library(emotion_server_fixture STATIC server_fixture.cpp test_agent.cpp)
target_include_directories(emotion_server_fixture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_server_fixture PUBLIC emotion_server_lib emotion_client
                      emotion_test_database Catch2::Catch2 PRIVATE emotion_warnings)

add_executable(server_tests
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
  export_calls_test.cpp
  transport_test.cpp
  playback_cursor_test.cpp
  live_session_test.cpp
  session_hub_test.cpp
  batching_test.cpp
  postgres_test.cpp
  replicas_test.cpp
  lease_store_test.cpp
  gate_records_test.cpp
  routine_check_test.cpp
  lease_lock_test.cpp
  listen_address_test.cpp
  worn_test.cpp
  expert_recording_test.cpp
  metrics_test.cpp
)
# The coach's test helpers (the built-in routine, a simulated live player).
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_link_libraries(server_tests PRIVATE emotion_server_fixture emotion_ops emotion_catch_main
                      emotion_test_support emotion_test_server emotion_test_database emotion_warnings)
target_compile_definitions(server_tests PRIVATE
  EMOTION_SERVER_PATH="$<TARGET_FILE:emotion-server>"
  EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>"
  EMOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_tests emotion-server emotionctl)
catch_discover_tests(server_tests TEST_PREFIX "server: " TEST_SPEC "~[postgres]"
                     EXTRA_ARGS -w NoTests)

set(EMOTION_TEST_POSTGRES_STATE ${CMAKE_BINARY_DIR}/tests/postgres)
add_test(NAME "postgres: start the test cluster"
         COMMAND ${PROJECT_SOURCE_DIR}/tests/support/postgres.sh start ${EMOTION_TEST_POSTGRES_STATE})
set_tests_properties("postgres: start the test cluster" PROPERTIES FIXTURES_SETUP postgres)
add_test(NAME "postgres: stop the test cluster"
         COMMAND ${PROJECT_SOURCE_DIR}/tests/support/postgres.sh stop ${EMOTION_TEST_POSTGRES_STATE})
set_tests_properties("postgres: stop the test cluster" PROPERTIES FIXTURES_CLEANUP postgres)
catch_discover_tests(server_tests TEST_PREFIX "server-pg: " TEST_SPEC "~[sqlite]"
                     EXTRA_ARGS -w NoTests
                     PROPERTIES FIXTURES_REQUIRED postgres SKIP_RETURN_CODE 77
                                ENVIRONMENT "EMOTION_TEST_POSTGRES=${EMOTION_TEST_POSTGRES_STATE}/conninfo")
