find_package(benchmark REQUIRED)

add_executable(feedback_bench feedback_bench.cpp)
target_link_libraries(feedback_bench PRIVATE emotion_common benchmark::benchmark emotion_warnings)
