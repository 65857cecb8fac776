// Dear ImGui on our window interface: input comes from InputState (so ImGui needs no GLFW back
// end), drawing goes through ImGui's OpenGL 3 back end into the bound framebuffer.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "emotion/status.h"
#include "window/window.h"

namespace emotion::render {

// The sizes of type the panels use. Each is a font of its own, rasterised at its size and snapped
// to whole pixels, so that a glyph's texels land one to one on pixels and the atlas is sampled
// without filtering (on llvmpipe a filtered texture lookup per pixel of every panel was a fifth
// of the frame).
enum class TextSize { kBody, kScore, kTitle, kCountdown };  // 1, 1.3, 1.45, 1.6 times the body

// Between ImGuiLayer::BeginFrame and EndFrame: text from here to PopTextSize in `size`.
void PushTextSize(TextSize size);
void PopTextSize();

class ImGuiLayer {
 public:
  // Needs a current GL 3.3 context. `font_path`: a TTF file (DejaVu Sans from Debian's
  // fonts-dejavu-core); when missing, ImGui's built-in font is used. `font_px`: TextSize::kBody.
  static Result<std::unique_ptr<ImGuiLayer>> Create(const std::string& font_path, float font_px);
  ~ImGuiLayer();
  ImGuiLayer(const ImGuiLayer&) = delete;
  ImGuiLayer& operator=(const ImGuiLayer&) = delete;

  // window_w/h: window coordinates of the input; fb_w/h: pixels drawn.
  void BeginFrame(const InputState& input, int window_w, int window_h, int fb_w, int fb_h,
                  double dt_s);
  // Ends the frame's panels (ImGui lays out its draw lists); true when they differ from the
  // previous frame's, false when they would draw the same pixels again.
  bool EndFrame();
  // Draws the panels laid out by EndFrame into the bound framebuffer.
  void Draw();
  // Whether ImGui wants the mouse this frame (then the camera leaves it alone).
  bool WantsMouse() const;

 private:
  ImGuiLayer() = default;
  std::vector<std::byte> last_, next_;  // the draw lists of the previous and this frame
};

}  // namespace emotion::render
