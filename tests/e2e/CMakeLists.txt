# The whole system: `deploy/demo.sh` (what `make demo` runs) with the real server, agent with the
# simulated player, emotionctl and the headless client, checked from the outside.
add_executable(e2e_tests e2e_test.cpp)
target_link_libraries(e2e_tests PRIVATE emotion_common emotion_catch_main emotion_test_support
                      emotion_warnings)
target_compile_definitions(e2e_tests PRIVATE
  EMOTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}" EMOTION_BUILD_DIR="${PROJECT_BINARY_DIR}"
  EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>")
add_dependencies(e2e_tests emotionctl emotion-server emotion-agent emotion-client emotion-web)
catch_discover_tests(e2e_tests TEST_PREFIX "e2e: " EXTRA_ARGS -w NoTests PROPERTIES TIMEOUT 600)

# One truth for a session: a live session on the emotion-server program with the agent's
# simulated player (the agent tests' fixture), its feedback then read through emotionctl, the
# client's results and the therapist's report.
add_executable(e2e_session_tests
  session_numbers_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/capture-agent/server_fixture.cpp
)
target_include_directories(e2e_session_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/capture-agent)
target_link_libraries(e2e_session_tests PRIVATE emotion_render_remote emotion_agent_lib emotion_client
                      emotion_proto emotion_catch_main emotion_test_support emotion_test_server
                      emotion_warnings)
target_compile_definitions(e2e_session_tests PRIVATE EMOTIONCTL_PATH="$<TARGET_FILE:emotionctl>")
add_dependencies(e2e_session_tests emotionctl emotion-server)
catch_discover_tests(e2e_session_tests TEST_PREFIX "e2e: " EXTRA_ARGS -w NoTests PROPERTIES TIMEOUT 600)
