# The rendering client, emotion-client (docs/client.md). One target per module folder; only
# window/ knows GLFW, only gl/ and ui/ call OpenGL, scene/ and model/ are plain math and logic
# that the tests run without a window.
find_package(OpenGL REQUIRED)
find_package(glfw3 CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)
pkg_check_modules(ALSA REQUIRED IMPORTED_TARGET alsa)

# Camera, capsule meshes, avatar placement, colours: no GL, no window.
add_library(emotion_render_scene STATIC
  scene/camera.cpp
  scene/body_mesh.cpp
  scene/avatar.cpp
  scene/palette.cpp
  scene/scene_frame.cpp
)
target_include_directories(emotion_render_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_render_scene PUBLIC emotion_common glm::glm PRIVATE emotion_warnings)

# PNG reading and writing.
add_library(emotion_render_image STATIC
  image/png.cpp
)
target_include_directories(emotion_render_image PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_render_image PUBLIC emotion_common PRIVATE ZLIB::ZLIB emotion_warnings)

# The window interface and its GLFW implementation.
add_library(emotion_render_window STATIC
  window/glfw_window.cpp
)
target_include_directories(emotion_render_window PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_render_window PUBLIC emotion_common PRIVATE glfw emotion_warnings)

# OpenGL drawing of a SceneFrame, offscreen targets.
add_library(emotion_render_gl STATIC
  gl/renderer.cpp
)
target_link_libraries(emotion_render_gl PUBLIC emotion_render_scene emotion_render_image
                      PRIVATE OpenGL::GL emotion_warnings)

# What each mode shows, from takes on disk: no GL, no network.
add_library(emotion_render_model STATIC
  model/view.cpp
  model/timeline.cpp
  model/offline.cpp
  model/today.cpp
)
target_link_libraries(emotion_render_model PUBLIC emotion_render_scene emotion_common
                      PRIVATE emotion_warnings)

# Dear ImGui panels and charts over the 3-D view.
add_library(emotion_render_ui STATIC
  ui/imgui_layer.cpp
  ui/panels.cpp
  ui/charts.cpp
  ui/today_panel.cpp
)
target_link_libraries(emotion_render_ui PUBLIC emotion_render_model emotion_render_window
                      PRIVATE PkgConfig::IMGUI OpenGL::GL ${CMAKE_DL_LIBS} emotion_warnings)

# Spoken prompts: espeak-ng, ALSA, WAV files.
add_library(emotion_render_speech STATIC
  speech/speech.cpp
)
target_include_directories(emotion_render_speech PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion_render_speech PUBLIC emotion_common
                      PRIVATE PkgConfig::ESPEAK_NG PkgConfig::ALSA Threads::Threads emotion_warnings)

# The server: Sessions.Watch, RequestCalibration, History.
add_library(emotion_render_remote STATIC
  remote/proto_convert.cpp
  remote/watch_session.cpp
  remote/session_calls.cpp
  remote/recording.cpp
  remote/today.cpp
)
target_link_libraries(emotion_render_remote PUBLIC emotion_render_model emotion_proto emotion_client
                      PRIVATE Threads::Threads emotion_warnings)

add_executable(emotion-client
  app/main.cpp
  app/options.cpp
  app/client_app.cpp
)
target_include_directories(emotion-client PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(emotion-client PRIVATE emotion_render_gl emotion_render_ui emotion_render_speech
                      emotion_render_remote emotion_render_window emotion_program emotion_warnings)
