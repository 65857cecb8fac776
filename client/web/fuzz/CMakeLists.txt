# libFuzzer target for what the portal parses from browsers (form bodies, multipart uploads,
# cookies, query strings) and from the server (watch events turned into the live view's JSON).
# Only with -DEMOTION_FUZZ=ON and clang.
set(EMOTION_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
add_executable(web_request_fuzz web_request_fuzz.cpp)
target_compile_options(web_request_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_options(web_request_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_libraries(web_request_fuzz PRIVATE emotion_web_lib emotion_warnings)
