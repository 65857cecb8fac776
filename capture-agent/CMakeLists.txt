# The capture agent: sensor sources (Xsens serial, SlimeVR UDP, simulated player, replay),
# calibration, the spool and the upload to the session server. docs/capture-agent.md.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

add_library(emotion_agent_lib STATIC
  options.cpp
  xbus.cpp
  xsens_source.cpp
  slimevr.cpp
  slimevr_source.cpp
  sim_source.cpp
  replay_source.cpp
  sensor_map.cpp
  pose_assembler.cpp
  spool.cpp
  uploader.cpp
  local_pose.cpp
  source_spec.cpp
  sensor_time.cpp
  agent.cpp
  usb_devices.cpp
  map_command.cpp
  devices_command.cpp
)
target_include_directories(emotion_agent_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_agent_lib
  PUBLIC emotion_common
  PRIVATE emotion_client emotion_proto Boost::boost PkgConfig::LIBUSB Threads::Threads emotion_warnings)

add_executable(emotion-agent main.cpp)
target_link_libraries(emotion-agent PRIVATE emotion_agent_lib emotion_client emotion_proto emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
