# emotion-web, the therapist's portal (docs/portal.md): Boost.Beast over Boost.Asio for HTTP,
# OpenSSL for HTTPS, the clients' library for gRPC and the shared report. Everything but main()
# is a library, so the handler tests run the portal in-process.
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

# The style sheet and the scripts are real files, compiled in (emotion_embed_files; assets.h).
set(EMOTION_WEB_STATIC_CPP ${CMAKE_CURRENT_BINARY_DIR}/static_files.cpp)
emotion_embed_files(kStaticFiles emotion::web ${EMOTION_WEB_STATIC_CPP} "the portal's static files"
  ${CMAKE_CURRENT_SOURCE_DIR}/static/portal.css
  ${CMAKE_CURRENT_SOURCE_DIR}/static/body.js
  ${CMAKE_CURRENT_SOURCE_DIR}/static/live.js
  ${CMAKE_CURRENT_SOURCE_DIR}/static/editor.js)

# The pages' templates (templates.h), compiled in the same way.
file(GLOB EMOTION_WEB_TEMPLATES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/templates/*.html)
set(EMOTION_WEB_TEMPLATES_CPP ${CMAKE_CURRENT_BINARY_DIR}/template_files.cpp)
emotion_embed_files(kTemplateFiles emotion::web ${EMOTION_WEB_TEMPLATES_CPP} "the portal's templates"
                    ${EMOTION_WEB_TEMPLATES})

add_library(emotion_web_lib STATIC
  http.cpp
  multipart.cpp
  live_feed.cpp
  assets.cpp
  routine_editor.cpp
  portal.cpp
  programme_section.cpp
  templates.cpp
  web_metrics.cpp
  web_options.cpp
  ${EMOTION_WEB_STATIC_CPP}
  ${EMOTION_WEB_TEMPLATES_CPP}
)
target_include_directories(emotion_web_lib PUBLIC .)
target_link_libraries(emotion_web_lib PUBLIC emotion_client emotion_proto emotion_common
                      OpenSSL::SSL OpenSSL::Crypto Threads::Threads emotion_ops emotion_program
                      PRIVATE PkgConfig::SODIUM emotion_warnings)

# Boost 1.74's Asio finds C++20 coroutines on GCC but not on clang 14, which has them without the
# old __cpp_coroutines macro Asio looks for: say so (the CI's sanitizer builds use clang).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  target_compile_definitions(emotion_web_lib PUBLIC BOOST_ASIO_HAS_CO_AWAIT BOOST_ASIO_HAS_STD_COROUTINE)
  # clang 14's -fsanitize=function cannot place its data for coroutine functions ("Cannot
  # represent a difference across sections"); every other UBSan check stays on.
  if(EMOTION_SANITIZE MATCHES "undefined")
    set_source_files_properties(http.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=function)
  endif()
endif()

add_executable(emotion-web main.cpp)
target_link_libraries(emotion-web PRIVATE emotion_web_lib emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
