# The clients' library: connection (server, log-in, TLS, keepalives, the bearer token) and frames
# on the wire, for the capture agent, the rendering client and emotionctl alike.
add_library(emotion_client STATIC
  src/connection.cpp
  src/frames.cpp
)
target_include_directories(emotion_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(emotion_client PUBLIC emotion_proto emotion_common PRIVATE emotion_warnings)
