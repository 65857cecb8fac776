# The rendering client: scene math, mode logic and files without a window, then emotion-client
# itself under Xvfb (xvfb-run, Mesa's llvmpipe).
# Under AddressSanitizer, the programs that open a GL window (emotion-client, run by the headless
# and remote tests) are not leak-checked: Mesa's driver, loaded and unloaded by GLFW, leaves
# allocations LeakSanitizer can no longer attribute once it is unmapped. Memory errors are still
# caught, and the code they share with the server is leak-checked in server_tests.
set(gl_properties)
if(EMOTION_SANITIZE MATCHES "address")
  set(gl_properties PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
endif()

add_executable(client_tests
  scene_test.cpp
  model_test.cpp
  media_test.cpp
)
target_link_libraries(client_tests PRIVATE emotion_render_scene emotion_render_model
                      emotion_render_image emotion_render_speech emotion_catch_main
                      emotion_test_support emotion_warnings)
catch_discover_tests(client_tests TEST_PREFIX "client: " EXTRA_ARGS -w NoTests)

# The clients' library (client/lib), used by the agent, the client and emotionctl, and the wire
# library's codecs (proto/) that every end shares.
add_executable(client_lib_tests
  connection_test.cpp
  codec_test.cpp
  token_file_test.cpp
)
target_link_libraries(client_lib_tests PRIVATE emotion_client emotion_catch_main emotion_test_support
                      emotion_warnings)
catch_discover_tests(client_lib_tests TEST_PREFIX "client: " EXTRA_ARGS -w NoTests)

add_executable(client_headless_tests
  headless_test.cpp
)
target_link_libraries(client_headless_tests PRIVATE emotion_render_model emotion_render_image
                      emotion_render_speech emotion_catch_main emotion_test_support emotion_warnings)
target_compile_definitions(client_headless_tests PRIVATE
                           EMOTION_CLIENT_PATH="$<TARGET_FILE:emotion-client>")
add_dependencies(client_headless_tests emotion-client)
catch_discover_tests(client_headless_tests TEST_PREFIX "client: " EXTRA_ARGS -w NoTests ${gl_properties})

# Against the real session server, in-process on port 0; its test fixture is shared.
add_executable(client_remote_tests
  remote_test.cpp
  today_test.cpp
)
target_link_libraries(client_remote_tests PRIVATE emotion_render_remote emotion_render_image
                      emotion_server_fixture emotion_agent_lib emotion_catch_main emotion_test_support
                      emotion_warnings)
target_compile_definitions(client_remote_tests PRIVATE
                           EMOTION_CLIENT_PATH="$<TARGET_FILE:emotion-client>")
add_dependencies(client_remote_tests emotion-client)
catch_discover_tests(client_remote_tests TEST_PREFIX "client: " EXTRA_ARGS -w NoTests ${gl_properties})
