# The capture agent, emotion-agent (docs/capture-agent.md). One target per room, each with its
# rule; every include is rooted at the repository ("capture-agent/upload/spool.h"). A sensor
# family is a folder of sources/, and only the agent's top (agent.h, source_spec.h, main.cpp)
# knows them all.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

# What every source is and shares: the Source interface, sensor time, the options of a --source
# spec, the thread of the sources that play readings at their times. No device, no socket.
add_library(emotion_agent_source STATIC
  sources/sensor_time.cpp
  sources/spec_options.cpp
  sources/paced_thread.cpp
)
target_include_directories(emotion_agent_source PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_agent_source PUBLIC emotion_common Threads::Threads
                      PRIVATE emotion_warnings)

# emotion_xbus, the Xbus codec and the .mtb logs, is sources/xsens/CMakeLists.txt's: the top
# level adds it whether or not the agent is built, for emotionctl's import.
# Xsens over Xbus: the serial device and its configuration, the replay of .mtb logs, and the
# USB discovery; the only user of libusb.
add_library(emotion_agent_xsens STATIC
  sources/xsens/xbus_link.cpp
  sources/xsens/xsens_source.cpp
  sources/xsens/mtb_source.cpp
  sources/xsens/usb_devices.cpp
)
target_link_libraries(emotion_agent_xsens PUBLIC emotion_agent_source emotion_xbus
                      PRIVATE Boost::boost PkgConfig::LIBUSB Threads::Threads emotion_warnings)

# SlimeVR trackers over UDP: the packet codec and the server the trackers talk to.
add_library(emotion_agent_slimevr STATIC
  sources/slimevr/slimevr.cpp
  sources/slimevr/slimevr_source.cpp
)
target_link_libraries(emotion_agent_slimevr PUBLIC emotion_agent_source
                      PRIVATE Boost::boost Threads::Threads emotion_warnings)

# A simulated player who follows a routine, and the replay of a take file: sources with no device.
add_library(emotion_agent_sim STATIC sources/sim/sim_source.cpp)
target_link_libraries(emotion_agent_sim PUBLIC emotion_agent_source PRIVATE emotion_warnings)
add_library(emotion_agent_replay STATIC sources/replay/replay_source.cpp)
target_link_libraries(emotion_agent_replay PUBLIC emotion_agent_source PRIVATE emotion_warnings)

# From sensor orientations to the player's pose: the map of sensors to segments, calibration,
# one frame from ten samples. Plain math over the Source interface.
add_library(emotion_agent_pose STATIC
  pose/sensor_map.cpp
  pose/pose_assembler.cpp
)
target_link_libraries(emotion_agent_pose PUBLIC emotion_agent_source PRIVATE emotion_warnings)

# Frames to the server: the spool on disk that keeps them while the server is away, and the
# uploader that holds the Ingest stream.
add_library(emotion_agent_upload STATIC
  upload/spool.cpp
  upload/uploader.cpp
)
target_link_libraries(emotion_agent_upload PUBLIC emotion_agent_pose
                      PRIVATE emotion_client emotion_proto Threads::Threads emotion_warnings)

# The local pose stream to the rendering client on the same machine (CaptureAgent).
add_library(emotion_agent_local STATIC local/local_pose.cpp)
target_link_libraries(emotion_agent_local PUBLIC emotion_agent_upload
                      PRIVATE emotion_client emotion_proto emotion_warnings)

# The agent's subcommands that are not a take: `devices` and `map`.
add_library(emotion_agent_commands STATIC
  commands/devices_command.cpp
  commands/map_command.cpp
)
target_link_libraries(emotion_agent_commands PUBLIC emotion_agent_xsens emotion_agent_slimevr
                      emotion_agent_pose PRIVATE emotion_warnings)

# The agent as one object (source, assembler, spool, uploader, local stream) and the factory
# that turns --source into a source of any family.
add_library(emotion_agent_lib STATIC
  source_spec.cpp
  agent.cpp
)
target_link_libraries(emotion_agent_lib
  PUBLIC emotion_agent_local emotion_agent_commands emotion_agent_xsens emotion_agent_slimevr
         emotion_agent_sim emotion_agent_replay
  PRIVATE emotion_client emotion_proto Threads::Threads emotion_warnings)

add_executable(emotion-agent main.cpp)
target_link_libraries(emotion-agent PRIVATE emotion_agent_lib emotion_client emotion_proto emotion_program
                      emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
