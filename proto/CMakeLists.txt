# The gRPC API (emotion.v1), generated once into one library that the programs link.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

add_library(emotion_proto STATIC
  emotion/v1/types.proto
  emotion/v1/accounts.proto
  emotion/v1/routines.proto
  emotion/v1/sessions.proto
  emotion/v1/history.proto
  emotion/v1/agent.proto
  emotion/v1/status.proto
  emotion/v1/programme.proto
  src/mutex_checks.cpp
  src/listen_address.cpp
  src/channel.cpp
  src/metadata.cpp
  src/codec.cpp
  src/refusal.cpp
)
set(EMOTION_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${EMOTION_PROTO_OUT})
protobuf_generate(TARGET emotion_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${EMOTION_PROTO_OUT})
protobuf_generate(TARGET emotion_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${EMOTION_PROTO_OUT})
target_include_directories(emotion_proto SYSTEM PUBLIC ${EMOTION_PROTO_OUT})
# Hand-written helpers beside the generated code (emotion/v1/names.h, mutex_checks.h,
# stream_limits.h, listen_address.h); the clients' own library is client/lib.
target_include_directories(emotion_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(emotion_proto PUBLIC protobuf::libprotobuf gRPC::grpc++ emotion_common
  PRIVATE absl::synchronization)
