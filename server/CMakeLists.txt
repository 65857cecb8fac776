# The session server (docs/server.md): storage, accounts, live sessions, history over gRPC.
add_subdirectory(storage)

find_package(gRPC CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_library(emotion_server_lib STATIC
  api_status.cpp
  model.cpp
  credentials.cpp
  store.cpp
  account_store.cpp
  routine_store.cpp
  session_store.cpp
  take_store.cpp
  lease_store.cpp
  peers.cpp
  ingest_writer.cpp
  live_session.cpp
  channels.cpp
  routine_cache.cpp
  session_hub.cpp
  stream_guard.cpp
  export_calls.cpp
  playback_takes.cpp
  proto_convert.cpp
  stream_codec.cpp
  playback_cursor.cpp
  grpc_status.cpp
  access.cpp
  accounts_service.cpp
  routines_service.cpp
  sessions_service.cpp
  history_service.cpp
  server.cpp
)
target_include_directories(emotion_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_server_lib
  PUBLIC emotion_common emotion_proto emotion_storage
  PRIVATE PkgConfig::SODIUM gRPC::grpc++_reflection emotion_client emotion_warnings)

add_executable(emotion-server main.cpp)
target_link_libraries(emotion-server PRIVATE emotion_server_lib emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
