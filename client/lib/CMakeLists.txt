# The clients' library: connection (server, log-in, TLS, keepalives, the bearer token), frames
# on the wire, the local pose stream's keys and the therapist's report, for the capture agent, the
# rendering client, emotionctl and the web portal alike.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_library(emotion_client STATIC
  src/connection.cpp
  src/local_pose.cpp
  src/report.cpp
  src/replica.cpp
  src/report_source.cpp
  src/token_keys.cpp
  src/token_file.cpp
)
target_include_directories(emotion_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(emotion_client PUBLIC emotion_proto emotion_common PRIVATE PkgConfig::SODIUM emotion_warnings)
