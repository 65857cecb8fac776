// The window is an interface: the rest of the client sees a GL 3.3 core context, a framebuffer
// size and input state, never GLFW (only glfw_window.cpp includes it). A hidden window serves
// the headless mode, where frames go to an offscreen framebuffer instead, and the benchmark,
// which draws into the hidden window's own framebuffer and swaps it as the visible window does.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "emotion/status.h"

namespace emotion::render {

// Keys the client reacts to (shortcuts and text fields). Indices into InputState::keys_down.
enum class Key {
  kTab,
  kLeft,
  kRight,
  kUp,
  kDown,
  kHome,
  kEnd,
  kDelete,
  kBackspace,
  kEnter,
  kEscape,
  kSpace,
  k1,
  k2,
  k3,
  kM,
  kCount
};

struct InputState {
  double mouse_x = 0, mouse_y = 0;   // in window coordinates (not framebuffer pixels)
  std::array<bool, 3> mouse_down{};  // left, right, middle
  double scroll_y = 0;               // wheel steps since the last PollEvents
  std::array<bool, static_cast<int>(Key::kCount)> keys_down{};
  std::array<bool, static_cast<int>(Key::kCount)> keys_pressed{};  // went down since last poll
  bool ctrl = false, shift = false, alt = false;
  std::vector<unsigned> characters;  // typed text since the last PollEvents (UTF-32)
};

struct WindowOptions {
  int width = 1280;
  int height = 720;
  std::string title = "E-Motion";
  bool visible = true;  // false: a hidden window, its framebuffer still width x height
  int samples = 4;      // multisampling of the default framebuffer
  bool vsync = true;    // only for a visible window
};

class Window {
 public:
  virtual ~Window() = default;
  virtual bool ShouldClose() const = 0;
  virtual void RequestClose() = 0;
  // Gathers input since the last call into input(); clears scroll, characters, keys_pressed.
  virtual void PollEvents() = 0;
  virtual void SwapBuffers() = 0;
  virtual void FramebufferSize(int& width, int& height) const = 0;
  virtual void WindowSize(int& width, int& height) const = 0;
  virtual const InputState& input() const = 0;
  // Seconds on a monotonic clock.
  virtual double Now() const = 0;
};

// Opens a window with a current OpenGL 3.3 core context on the calling thread. Fails with a
// message when there is no display or the driver offers no 3.3 core context.
Result<std::unique_ptr<Window>> OpenWindow(const WindowOptions& options);

}  // namespace emotion::render
