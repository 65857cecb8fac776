# What every program shows its operators (docs/operations.md, "Metrics" and "Logs"): the one place
# that serves Prometheus' exposition, and the one that writes log lines (to the journal's
# structured fields under systemd). Programs make their own families on a prometheus::Registry.
if(EMOTION_BUILD_SERVER OR EMOTION_BUILD_WEB)
  find_package(prometheus-cpp CONFIG REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

  add_library(emotion_ops STATIC metrics.cpp log.cpp)
  target_include_directories(emotion_ops PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(emotion_ops PUBLIC emotion_common prometheus-cpp::core
                        PRIVATE prometheus-cpp::pull PkgConfig::SYSTEMD emotion_warnings)
endif()

# What the programs' main() share: the command-line parser of all five (flags.h, with
# Boost.Program_options for the syntax), and the daemons' stop signals and port file (program.h).
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
add_library(emotion_program STATIC flags.cpp program.cpp)
target_include_directories(emotion_program PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_program PUBLIC emotion_common PRIVATE Boost::program_options
                      emotion_warnings)
