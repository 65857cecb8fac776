# libFuzzer target for the server's request validation (docs/server.md, "Fuzzing"). Only with
# -DEMOTION_FUZZ=ON and clang.
set(EMOTION_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
add_executable(request_fuzz request_fuzz.cpp)
target_compile_options(request_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_options(request_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_libraries(request_fuzz PRIVATE emotion_server_lib emotion_warnings)
