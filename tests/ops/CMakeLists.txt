# The programs' shared parts in ops/: the command-line parser (flags.h).
add_executable(ops_tests flags_test.cpp)
target_link_libraries(ops_tests PRIVATE emotion_program emotion_catch_main emotion_warnings)
catch_discover_tests(ops_tests TEST_PREFIX "ops: " EXTRA_ARGS -w NoTests)
