# The rendering client: scene math, mode logic and files without a window, then emotion-client
# itself under Xvfb (xvfb-run, Mesa's llvmpipe).
add_executable(client_tests
  scene_test.cpp
  model_test.cpp
  media_test.cpp
)
target_link_libraries(client_tests PRIVATE emotion_render_scene emotion_render_model
                      emotion_render_image emotion_render_speech emotion_catch_main
                      emotion_test_support emotion_warnings)
catch_discover_tests(client_tests TEST_PREFIX "client: ")

add_executable(client_headless_tests
  headless_test.cpp
)
target_link_libraries(client_headless_tests PRIVATE emotion_render_model emotion_render_image
                      emotion_render_speech emotion_catch_main emotion_test_support emotion_warnings)
target_compile_definitions(client_headless_tests PRIVATE
                           EMOTION_CLIENT_PATH="$<TARGET_FILE:emotion-client>")
add_dependencies(client_headless_tests emotion-client)
catch_discover_tests(client_headless_tests TEST_PREFIX "client: ")

# Against the real session server, in-process on port 0; its test fixture is shared.
add_executable(client_remote_tests
  remote_test.cpp
  ../server/server_fixture.cpp
  ../server/test_agent.cpp
)
target_include_directories(client_remote_tests PRIVATE ../server)
target_link_libraries(client_remote_tests PRIVATE emotion_render_remote emotion_render_image
                      emotion_server_lib emotion_catch_main emotion_test_support emotion_warnings)
target_compile_definitions(client_remote_tests PRIVATE
                           EMOTION_CLIENT_PATH="$<TARGET_FILE:emotion-client>")
add_dependencies(client_remote_tests emotion-client)
catch_discover_tests(client_remote_tests TEST_PREFIX "client: ")
