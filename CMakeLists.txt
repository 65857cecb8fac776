cmake_minimum_required(VERSION 3.25)
project(emotion VERSION 0.5.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(EMOTION_BUILD_TESTS "Build the Catch2 tests and benchmarks" OFF)
option(EMOTION_BUILD_BENCH "With the tests, build the benchmarks (tests/bench/)" ON)
# A clinic server needs no OpenGL, a player's PC may not need the server: each program can be left
# out. `make demo` and `make test` build everything.
option(EMOTION_BUILD_SERVER "Build emotion-server" ON)
option(EMOTION_BUILD_AGENT "Build emotion-agent" ON)
option(EMOTION_BUILD_CLIENT "Build emotion-client (needs OpenGL, GLFW, Dear ImGui)" ON)
option(EMOTION_BUILD_WEB "Build emotion-web, the therapist's portal (Boost.Beast)" ON)
option(EMOTION_FUZZ "Build the libFuzzer targets for the parsers of untrusted bytes (clang only)" OFF)

# Sanitized trees for CI (.ci/run, docs/development.md): every target
# built with these clang sanitizers, e.g. -DEMOTION_SANITIZE=address,undefined or =thread.
set(EMOTION_SANITIZE "" CACHE STRING "Sanitizers for every target (clang), e.g. address,undefined")
if(EMOTION_SANITIZE)
  # A sanitized tree is for running the tests: only the line tables a sanitizer's stack trace
  # needs, which builds it a tenth faster than full debug information. -O2 still: the coach's
  # tests run half as long again at -O1, and building at -O1 gains little.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -gline-tables-only -DNDEBUG")
  add_compile_options(-fsanitize=${EMOTION_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${EMOTION_SANITIZE})
endif()
if(EMOTION_FUZZ)
  # Coverage in every library a fuzzer links, not only in its own file, so libFuzzer sees the
  # parsers' branches. Programs other than the fuzzers run unchanged, only a little slower.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Warnings for our own targets only; third-party headers come in as SYSTEM.
add_library(emotion_warnings INTERFACE)
target_compile_options(emotion_warnings INTERFACE -Wall -Wextra -Wpedantic)
# clang proves the locking the ABSL_GUARDED_BY annotations state (emotion/mutex.h); the CI's clang
# build (.ci/run) fails on any breach.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  target_compile_options(emotion_warnings INTERFACE -Wthread-safety -Werror=thread-safety)
endif()

find_package(glm CONFIG REQUIRED)

# Files compiled into a program: OUT, a C++ file of the array NAMESPACE::VAR of (file name, text)
# and its length VARCount, made at build time from the files after WHAT (what the build says it
# embeds). The portal's static files and templates and the report's templates are kept so.
function(emotion_embed_files VAR NAMESPACE OUT WHAT)
  add_custom_command(
    OUTPUT ${OUT}
    COMMAND ${CMAKE_COMMAND} -DOUT=${OUT} "-DFILES=${ARGN}" -DVAR=${VAR} -DNAMESPACE=${NAMESPACE}
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    COMMENT "Embedding ${WHAT}"
    VERBATIM)
endfunction()

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(client/lib)
add_subdirectory(ops)  # emotion_program for every program; emotion_ops for the server and portal
add_subdirectory(capture-agent/sources/xsens)  # the Xbus codec: the agent's and emotionctl's
if(EMOTION_BUILD_SERVER)
  add_subdirectory(server)
endif()
if(EMOTION_BUILD_AGENT)
  add_subdirectory(capture-agent)
endif()
if(EMOTION_BUILD_CLIENT)
  add_subdirectory(client/render)
endif()
add_subdirectory(client/emotionctl)
if(EMOTION_BUILD_WEB)
  add_subdirectory(client/web)
endif()

# `make package`: the Debian packages of the programs built (deploy/debian/).
include(deploy/debian/packaging.cmake)

if(EMOTION_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 REQUIRED)
  add_subdirectory(tests)
endif()
