# Tests of the capture agent (issue 5): sources against fakes that speak the real wire protocols
# (a pseudo-terminal Xbus device, loopback UDP SlimeVR trackers), and the spool against the real
# session server.
add_executable(agent_tests
  fake_xbus_device.cpp
  xbus_test.cpp
  xsens_source_test.cpp
  slimevr_source_test.cpp
  sim_source_test.cpp
  replay_and_map_test.cpp
)
target_link_libraries(agent_tests PRIVATE emotion_agent_lib emotion_catch_main emotion_test_support
                      emotion_warnings util)
catch_discover_tests(agent_tests TEST_PREFIX "agent: ")
