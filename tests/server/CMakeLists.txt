# The session server's integration tests: the real server (in-process on port 0, or the
# emotion-server program as a child process), a real database, real gRPC clients. They run twice:
# on an SQLite file ("server: ...") and on PostgreSQL ("server-pg: ...", a database of their own
# in a cluster that the postgres fixture starts for the run and removes after it;
# tests/support/postgres.sh). Tests tagged [sqlite] or [postgres] check one engine's own ways and
# run only against it.
# The real server for a test and a test agent, shared with the portal's and the client's tests
# (built once).
add_library(emotion_server_fixture STATIC server_fixture.cpp test_agent.cpp session_bus.cpp)
target_include_directories(emotion_server_fixture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(PkgConfig REQUIRED)
pkg_check_modules(FIXTURE_SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)  # session_bus.cpp: sd-bus
target_link_libraries(emotion_server_fixture PUBLIC emotion_server_lib emotion_client
                      emotion_test_database Catch2::Catch2 PkgConfig::FIXTURE_SYSTEMD
                      PRIVATE emotion_warnings)

# What a server serves of its database, for the upgrade test and for making its fixtures
# (tests/data/upgrades/make-fixture.sh runs upgrade_snapshot against a released server).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNAPSHOT_SODIUM REQUIRED IMPORTED_TARGET libsodium)
add_library(emotion_upgrade_snapshot STATIC upgrade_snapshot.cpp)
target_include_directories(emotion_upgrade_snapshot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_upgrade_snapshot PUBLIC emotion_proto PRIVATE PkgConfig::SNAPSHOT_SODIUM
                      emotion_warnings)
add_executable(upgrade_snapshot upgrade_snapshot_main.cpp)
target_link_libraries(upgrade_snapshot PRIVATE emotion_upgrade_snapshot emotion_warnings)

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
  upgrade_test.cpp
  programme_test.cpp
)
# The coach's test helpers (the built-in routine, a simulated live player).
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_link_libraries(server_tests PRIVATE emotion_server_fixture emotion_upgrade_snapshot emotion_ops emotion_catch_main
                      emotion_test_support emotion_test_server emotion_test_database emotion_warnings)
target_compile_definitions(server_tests PRIVATE
  EMOTION_SERVER_PATH="$<TARGET_FILE:emotion-server>"
  EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>"
  EMOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_tests emotion-server emotionctl)
# Today's API as a descriptor set, for the test that it only adds to each release's
# (tests/data/upgrades/VERSION/api.pb; upgrade_test.cpp).
file(GLOB api_protos ${PROJECT_SOURCE_DIR}/proto/emotion/v1/*.proto)
set(EMOTION_API_SET ${CMAKE_CURRENT_BINARY_DIR}/api-current.pb)
add_custom_command(OUTPUT ${EMOTION_API_SET}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --include_imports --descriptor_set_out=${EMOTION_API_SET}
          -I ${PROJECT_SOURCE_DIR}/proto ${api_protos}
  DEPENDS ${api_protos} VERBATIM)
add_custom_target(emotion_api_sets DEPENDS ${EMOTION_API_SET})
add_dependencies(server_tests emotion_api_sets)
target_compile_definitions(server_tests PRIVATE EMOTION_API_SET="${EMOTION_API_SET}")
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
