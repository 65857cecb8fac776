# Tests of the capture agent (issue 5): sources against fakes that speak the real wire protocols
# (a pseudo-terminal Xbus device, loopback UDP SlimeVR trackers), and the spool against the real
# session server (the emotion-server program, a real SQLite file).
add_executable(agent_tests
  fake_xbus_device.cpp
  xbus_test.cpp
  xsens_source_test.cpp
  mtb_test.cpp
  slimevr_source_test.cpp
  sim_source_test.cpp
  replay_and_map_test.cpp
  sensor_time_test.cpp
  spool_test.cpp
)
target_link_libraries(agent_tests PRIVATE emotion_agent_lib emotion_catch_main emotion_test_support
                      emotion_warnings util)
# The .mtb import is emotionctl's: run as the real program (mtb_test.cpp).
target_compile_definitions(agent_tests PRIVATE EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>")
add_dependencies(agent_tests emotionctl)
catch_discover_tests(agent_tests TEST_PREFIX "agent: " EXTRA_ARGS -w NoTests)

# Against the real server: only when the server is built.
if(TARGET emotion-server)
  add_executable(agent_server_tests
    server_fixture.cpp
    spool_server_test.cpp
    drift_server_test.cpp
    uploader_server_test.cpp
    sensor_status_server_test.cpp
    local_pose_server_test.cpp
    replicas_server_test.cpp
    worn_server_test.cpp
  )
  target_link_libraries(agent_server_tests PRIVATE emotion_agent_lib emotion_client emotion_proto emotion_catch_main
                        emotion_test_support emotion_test_server emotion_test_database emotion_warnings)
  target_compile_definitions(agent_server_tests PRIVATE EMOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(agent_server_tests emotion-server)
  catch_discover_tests(agent_server_tests TEST_PREFIX "agent: " TEST_SPEC "~[replicas]"
                       EXTRA_ARGS -w NoTests)
  # Replicas share a database as a service does: PostgreSQL, the run's cluster (tests/server).
  catch_discover_tests(agent_server_tests TEST_PREFIX "agent-pg: " TEST_SPEC "[replicas]"
                       EXTRA_ARGS -w NoTests
                       PROPERTIES FIXTURES_REQUIRED postgres SKIP_RETURN_CODE 77
                                  ENVIRONMENT "EMOTION_TEST_POSTGRES=${CMAKE_BINARY_DIR}/tests/postgres/conninfo")
endif()
