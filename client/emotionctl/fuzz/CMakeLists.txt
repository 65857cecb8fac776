# libFuzzer target for the home reminder's settings file (reminder.h). Only with
# -DEMOTION_FUZZ=ON and clang.
set(EMOTION_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
add_executable(reminder_fuzz reminder_fuzz.cpp)
target_compile_options(reminder_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_options(reminder_fuzz PRIVATE ${EMOTION_FUZZ_FLAGS})
target_link_libraries(reminder_fuzz PRIVATE emotionctl_lib emotion_warnings)
