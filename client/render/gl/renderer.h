// Draws a SceneFrame with OpenGL 3.3 core: a sky gradient, a floor with a soft grid and blob
// shadows, and the avatars as lit capsule meshes (opaque ones first, translucent ones after,
// without depth writes). The sky and floor are drawn once per camera and copied into each frame,
// and whole pictures can be kept and shown again (docs/client.md, "How a frame is drawn").
// Needs a current GL context; one thread.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "emotion/skeleton.h"
#include "image/png.h"
#include "scene/scene_frame.h"

namespace emotion::render {

class Renderer {
 public:
  // Compiles the shaders and uploads the body meshes for `body`.
  static Result<std::unique_ptr<Renderer>> Create(const BodyDimensions& body);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // The OpenGL driver's renderer and version strings ("llvmpipe (LLVM 15.0.6, 256 bits), 4.5 ...").
  static std::string DeviceName();

  // Into the currently bound framebuffer, viewport width x height pixels.
  void Draw(const SceneFrame& frame, int width, int height);

  // What the bound framebuffer holds kept, to be shown again by ShowKept while it does not
  // change: the scene alone (Draw's picture, before the panels) or the complete frame. On
  // llvmpipe both are memory copies. False when it cannot be kept.
  enum class Kept { kScene, kFrame };
  bool Keep(Kept what, int width, int height);
  // The picture last kept as `what`, copied into the bound framebuffer; false when there is none
  // for a framebuffer like this one (then draw it). The caller knows whether it is still right.
  bool ShowKept(Kept what, int width, int height);

 private:
  struct Gpu;
  explicit Renderer(std::unique_ptr<Gpu> gpu);
  std::unique_ptr<Gpu> gpu_;
};

// An offscreen framebuffer; when multisampled, resolved into a single-sampled one to read back.
class OffscreenTarget {
 public:
  static Result<std::unique_ptr<OffscreenTarget>> Create(int width, int height, int samples);
  ~OffscreenTarget();
  OffscreenTarget(const OffscreenTarget&) = delete;
  OffscreenTarget& operator=(const OffscreenTarget&) = delete;

  void Bind();
  // Resolves the samples and reads the picture (top row first). Leaves the default framebuffer
  // bound.
  Image Read();

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  OffscreenTarget() = default;
  void Resolve();
  int width_ = 0, height_ = 0;
  unsigned msaa_fbo_ = 0, colour_rb_ = 0, depth_rb_ = 0;
  unsigned resolve_fbo_ = 0, resolve_rb_ = 0;
};

// The bound read framebuffer's lower-left width x height pixels (top row first); for the default
// framebuffer, its back buffer before the swap.
Image ReadFramebuffer(int width, int height);

}  // namespace emotion::render
