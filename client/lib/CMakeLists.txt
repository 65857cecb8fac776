# The clients' library: connection (server, log-in, TLS, keepalives, the bearer token), frames
# on the wire, the local pose stream's keys, the therapist's report and the templates it and the
# portal's pages are made from, for the capture agent, the rendering client, emotionctl and the
# web portal alike.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

# The report's templates and style sheet (report.h, templates.h), compiled in.
file(GLOB EMOTION_REPORT_TEMPLATES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/templates/*)
set(EMOTION_REPORT_TEMPLATES_CPP ${CMAKE_CURRENT_BINARY_DIR}/report_files.cpp)
emotion_embed_files(kReportFiles emotion::client ${EMOTION_REPORT_TEMPLATES_CPP} "the report's templates"
                    ${EMOTION_REPORT_TEMPLATES})

add_library(emotion_client STATIC
  ${EMOTION_REPORT_TEMPLATES_CPP}
  src/connection.cpp
  src/local_pose.cpp
  src/report.cpp
  src/replica.cpp
  src/report_source.cpp
  src/templates.cpp
  src/token_keys.cpp
  src/token_file.cpp
)
target_include_directories(emotion_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(emotion_client PUBLIC emotion_proto emotion_common PRIVATE PkgConfig::SODIUM emotion_warnings)
