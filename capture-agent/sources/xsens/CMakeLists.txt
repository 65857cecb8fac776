# The Xbus codec and MT Manager's .mtb logs: pure bytes, no device, no I/O. The agent's Xsens
# source (capture-agent/CMakeLists.txt) and emotionctl's import both use it, so the top level
# adds this folder even when the agent is not built.
add_library(emotion_xbus STATIC
  xbus.cpp
  mtb.cpp
)
target_include_directories(emotion_xbus PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_xbus PUBLIC emotion_common PRIVATE emotion_warnings)
