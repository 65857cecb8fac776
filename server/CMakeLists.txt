# The session server, emotion-server (docs/server.md). One target per room, each with its rule;
# every include is rooted at the repository ("server/live/session_hub.h"). The rooms depend
# downwards only: rpc/ on live/ and programme/, those on store/ and metrics/, those on model/ (and
# store/ on storage/).
add_subdirectory(storage)

find_package(gRPC CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

# The server's plain values (accounts, routines, sessions) and its error type: no SQL, no gRPC.
add_library(emotion_server_model STATIC
  model/model.cpp
  model/api_status.cpp
)
target_include_directories(emotion_server_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_server_model PUBLIC emotion_common PRIVATE emotion_warnings)

# What the server counts for its operators, as Prometheus families (docs/operations.md,
# "Metrics"): the only room that knows prometheus-cpp.
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(emotion_server_metrics STATIC metrics/server_metrics.cpp)
target_link_libraries(emotion_server_metrics PUBLIC emotion_server_model
                      PRIVATE prometheus-cpp::core emotion_warnings)

# The tables: one store per kind of record over storage/'s engines, and the password hashes. The
# only SQL of the server is here; store_sql.h is for this room's files alone.
add_library(emotion_server_store STATIC
  store/store.cpp
  store/credentials.cpp
  store/account_store.cpp
  store/routine_store.cpp
  store/session_store.cpp
  store/take_store.cpp
  store/lease_store.cpp
  store/programme_store.cpp
)
target_link_libraries(emotion_server_store PUBLIC emotion_server_model emotion_storage
                      PRIVATE PkgConfig::SODIUM emotion_warnings)

# The home programme over the stores (docs/programme.md): a patient's programme today, in their
# own time zone, and the gate a new session is prescribed. Domain values only.
add_library(emotion_server_programme STATIC programme/programme_view.cpp)
target_link_libraries(emotion_server_programme PUBLIC emotion_server_store
                      PRIVATE absl::time emotion_warnings)

# Live sessions in memory: the hub, its leases (lease_keeper.h) and finisher (finisher.h), each
# session's coach, its outbound channels, the writer that makes frames durable, the routines and
# takes held for playback. Domain values in and out; no gRPC type and no protobuf message here.
add_library(emotion_server_live STATIC
  live/live_session.cpp
  live/channels.cpp
  live/ingest_writer.cpp
  live/routine_cache.cpp
  live/session_hub.cpp
  live/lease_keeper.cpp
  live/finisher.cpp
  live/playback_takes.cpp
  live/playback_cursor.cpp
)
target_link_libraries(emotion_server_live PUBLIC emotion_server_store emotion_server_metrics
                      PRIVATE emotion_ops emotion_warnings)

# The gRPC face: the four services and their reactors, who may call what, the conversion of
# messages to domain values at the edge, the guards of long streams, the channels to peers.
add_library(emotion_server_rpc STATIC
  rpc/proto_convert.cpp
  rpc/stream_codec.cpp
  rpc/grpc_status.cpp
  rpc/access.cpp
  rpc/stream_guard.cpp
  rpc/export_calls.cpp
  rpc/peers.cpp
  rpc/accounts_service.cpp
  rpc/routines_service.cpp
  rpc/sessions_service.cpp
  rpc/history_service.cpp
  rpc/programmes_service.cpp
)
target_link_libraries(emotion_server_rpc PUBLIC emotion_server_live emotion_server_programme
                      emotion_proto
                      PRIVATE emotion_ops emotion_warnings)

# The server as one object (its options, its listeners, start and stop) and the program.
add_library(emotion_server_lib STATIC
  server.cpp
)
target_link_libraries(emotion_server_lib
  PUBLIC emotion_server_rpc
  PRIVATE gRPC::grpc++_reflection emotion_ops emotion_warnings)

add_executable(emotion-server main.cpp)
target_link_libraries(emotion-server PRIVATE emotion_server_lib emotion_ops emotion_program emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
