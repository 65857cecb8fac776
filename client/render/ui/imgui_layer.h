// Dear ImGui on our window interface: input comes from InputState (so ImGui needs no GLFW back
// end), drawing goes through ImGui's OpenGL 3 back end into the bound framebuffer.
#pragma once

#include <memory>
#include <string>

#include "emotion/status.h"
#include "window/window.h"

namespace emotion::render {

class ImGuiLayer {
 public:
  // Needs a current GL 3.3 context. `font_path`: a TTF file (DejaVu Sans from Debian's
  // fonts-dejavu-core); when missing, ImGui's built-in font is used.
  static Result<std::unique_ptr<ImGuiLayer>> Create(const std::string& font_path, float font_px);
  ~ImGuiLayer();
  ImGuiLayer(const ImGuiLayer&) = delete;
  ImGuiLayer& operator=(const ImGuiLayer&) = delete;

  // window_w/h: window coordinates of the input; fb_w/h: pixels drawn.
  void BeginFrame(const InputState& input, int window_w, int window_h, int fb_w, int fb_h, double dt_s);
  void EndFrame();
  // Whether ImGui wants the mouse this frame (then the camera leaves it alone).
  bool WantsMouse() const;

 private:
  ImGuiLayer() = default;
};

}  // namespace emotion::render
