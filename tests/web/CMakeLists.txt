# The web portal (client/web): its handlers through the real HTTP server against the real session
# server, in-process on port 0 (portal_test.cpp), and a real browser (browser_test.py).
add_executable(web_tests
  portal_test.cpp
  templates_test.cpp
  web_options_test.cpp
)
target_link_libraries(web_tests PRIVATE emotion_web_lib emotion_server_fixture emotion_catch_main
                      emotion_test_support emotion_warnings)
catch_discover_tests(web_tests TEST_PREFIX "web: " EXTRA_ARGS -w NoTests)

# A real browser: headless Chromium driven by Debian's python3-selenium (Debian's own python3,
# whatever python3 comes first on the PATH). Exit code 77: Chromium, its driver or Selenium is
# missing, and the test says so. Its screenshots of every page go to screenshots/ here; copies are
# in docs/screenshots/.
add_test(NAME "web: a therapist and a player in a real browser"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py ${PROJECT_BINARY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/screenshots)
set_tests_properties("web: a therapist and a player in a real browser" PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
add_dependencies(web_tests emotion-server emotion-web emotion-agent emotionctl)

# As a clinic runs it: HTTPS to the browser with the trial certificates, gRPC over TLS to the server.
add_test(NAME "web: HTTPS to the browser and TLS to the server, as at a clinic"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tls_test.py ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties("web: HTTPS to the browser and TLS to the server, as at a clinic" PROPERTIES TIMEOUT 120)
