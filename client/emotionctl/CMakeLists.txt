add_executable(emotionctl
  main.cpp
)
target_link_libraries(emotionctl PRIVATE emotion_common emotion_warnings)
