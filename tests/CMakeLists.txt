include(Catch)

# Catch2's main, compiled once for every test program.
add_library(emotion_catch_main STATIC catch_main.cpp)
target_link_libraries(emotion_catch_main PUBLIC Catch2::Catch2)

# Helpers shared by tests: temporary folders, paths of built programs.
add_library(emotion_test_support INTERFACE)
target_include_directories(emotion_test_support INTERFACE support)

add_subdirectory(common)
add_subdirectory(emotionctl)
add_subdirectory(server)
add_subdirectory(capture-agent)
add_subdirectory(client)
add_subdirectory(bench)
