# emotionctl: everything but main() is a library, so tests can call the report and the parsers;
# it links on its own (args.cpp has Fail and UsageError, which every command uses).
add_library(emotionctl_lib STATIC
  args.cpp
  files.cpp
  routine_commands.cpp
  take_commands.cpp
  mtmanager_command.cpp
  feedback_command.cpp
  remote.cpp
  remote_commands.cpp
  programme_commands.cpp
  reminder.cpp
  reminder_commands.cpp
  notify.cpp
  report_command.cpp
)
target_include_directories(emotionctl_lib PUBLIC .)
target_link_libraries(emotionctl_lib PUBLIC emotion_common PRIVATE emotion_program emotion_warnings)
# MT Manager's .mtb logs are Xbus messages: the agent's codec (capture-agent/sources/xsens).
target_link_libraries(emotionctl_lib PRIVATE emotion_xbus)
# The remote commands talk to the session server (remote_commands.cpp).
target_link_libraries(emotionctl_lib PUBLIC emotion_client PRIVATE emotion_proto)
# The reminder's notifications: sd-bus on the session bus (notify.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
target_link_libraries(emotionctl_lib PRIVATE PkgConfig::SYSTEMD)

add_executable(emotionctl main.cpp)
target_link_libraries(emotionctl PRIVATE emotionctl_lib emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
