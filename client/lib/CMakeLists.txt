# The clients' library: connection (server, log-in, TLS, keepalives, the bearer token), frames
# on the wire and the local pose stream's keys, for the capture agent, the rendering client and
# emotionctl alike.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_library(emotion_client STATIC
  src/connection.cpp
  src/frames.cpp
  src/local_pose.cpp
)
target_include_directories(emotion_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(emotion_client PUBLIC emotion_proto emotion_common PRIVATE PkgConfig::SODIUM emotion_warnings)
