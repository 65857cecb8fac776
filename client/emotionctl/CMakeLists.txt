add_executable(emotionctl
  main.cpp
  args.cpp
  files.cpp
  routine_commands.cpp
  take_commands.cpp
  feedback_command.cpp
  remote_commands.cpp
)
target_link_libraries(emotionctl PRIVATE emotion_common emotion_warnings)
