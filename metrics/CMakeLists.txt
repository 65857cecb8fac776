# What every program shows its operators (docs/operations.md, "Metrics"): the one place that
# serves Prometheus' exposition. Programs make their own families on a prometheus::Registry.
find_package(prometheus-cpp CONFIG REQUIRED)

add_library(emotion_metrics STATIC listener.cpp)
target_include_directories(emotion_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_metrics PUBLIC emotion_common prometheus-cpp::core
                      PRIVATE prometheus-cpp::pull emotion_warnings)
