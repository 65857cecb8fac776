// The one file that includes GLFW.
#include <GLFW/glfw3.h>

#include "window/window.h"

namespace emotion::render {
namespace {

std::string g_last_glfw_error;  // written by the error callback, read right after a failing call

void OnGlfwError(int code, const char* description) {
  g_last_glfw_error =
      "GLFW error " + std::to_string(code) + ": " + (description ? description : "");
}

int GlfwKey(Key k) {
  switch (k) {
    case Key::kTab:
      return GLFW_KEY_TAB;
    case Key::kLeft:
      return GLFW_KEY_LEFT;
    case Key::kRight:
      return GLFW_KEY_RIGHT;
    case Key::kUp:
      return GLFW_KEY_UP;
    case Key::kDown:
      return GLFW_KEY_DOWN;
    case Key::kHome:
      return GLFW_KEY_HOME;
    case Key::kEnd:
      return GLFW_KEY_END;
    case Key::kDelete:
      return GLFW_KEY_DELETE;
    case Key::kBackspace:
      return GLFW_KEY_BACKSPACE;
    case Key::kEnter:
      return GLFW_KEY_ENTER;
    case Key::kEscape:
      return GLFW_KEY_ESCAPE;
    case Key::kSpace:
      return GLFW_KEY_SPACE;
    case Key::k1:
      return GLFW_KEY_1;
    case Key::k2:
      return GLFW_KEY_2;
    case Key::k3:
      return GLFW_KEY_3;
    case Key::kM:
      return GLFW_KEY_M;
    case Key::kCount:
      break;
  }
  return GLFW_KEY_UNKNOWN;
}

class GlfwWindow final : public Window {
 public:
  explicit GlfwWindow(GLFWwindow* window) : window_(window) {
    glfwSetWindowUserPointer(window_, this);
    glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) {
      static_cast<GlfwWindow*>(glfwGetWindowUserPointer(w))->input_.scroll_y += dy;
    });
    glfwSetCharCallback(window_, [](GLFWwindow* w, unsigned c) {
      static_cast<GlfwWindow*>(glfwGetWindowUserPointer(w))->input_.characters.push_back(c);
    });
  }
  ~GlfwWindow() override {
    glfwDestroyWindow(window_);
    glfwTerminate();
  }

  bool ShouldClose() const override { return glfwWindowShouldClose(window_) != 0; }
  void RequestClose() override { glfwSetWindowShouldClose(window_, GLFW_TRUE); }

  void PollEvents() override {
    input_.scroll_y = 0;
    input_.characters.clear();
    glfwPollEvents();
    glfwGetCursorPos(window_, &input_.mouse_x, &input_.mouse_y);
    const int buttons[3] = {GLFW_MOUSE_BUTTON_LEFT, GLFW_MOUSE_BUTTON_RIGHT,
                            GLFW_MOUSE_BUTTON_MIDDLE};
    for (int i = 0; i < 3; ++i)
      input_.mouse_down[static_cast<std::size_t>(i)] =
          glfwGetMouseButton(window_, buttons[i]) == GLFW_PRESS;
    for (int k = 0; k < static_cast<int>(Key::kCount); ++k) {
      const bool down = glfwGetKey(window_, GlfwKey(static_cast<Key>(k))) == GLFW_PRESS;
      const auto i = static_cast<std::size_t>(k);
      input_.keys_pressed[i] = down && !input_.keys_down[i];
      input_.keys_down[i] = down;
    }
    auto held = [&](int a, int b) {
      return glfwGetKey(window_, a) == GLFW_PRESS || glfwGetKey(window_, b) == GLFW_PRESS;
    };
    input_.ctrl = held(GLFW_KEY_LEFT_CONTROL, GLFW_KEY_RIGHT_CONTROL);
    input_.shift = held(GLFW_KEY_LEFT_SHIFT, GLFW_KEY_RIGHT_SHIFT);
    input_.alt = held(GLFW_KEY_LEFT_ALT, GLFW_KEY_RIGHT_ALT);
  }

  void SwapBuffers() override { glfwSwapBuffers(window_); }
  void FramebufferSize(int& w, int& h) const override { glfwGetFramebufferSize(window_, &w, &h); }
  void WindowSize(int& w, int& h) const override { glfwGetWindowSize(window_, &w, &h); }
  const InputState& input() const override { return input_; }
  double Now() const override { return glfwGetTime(); }

 private:
  GLFWwindow* window_;
  InputState input_;
};

}  // namespace

Result<std::unique_ptr<Window>> OpenWindow(const WindowOptions& options) {
  glfwSetErrorCallback(OnGlfwError);
  if (glfwInit() != GLFW_TRUE) {
    return Status::FailedPrecondition("cannot open a window (no display? run under xvfb-run): " +
                                      g_last_glfw_error);
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, options.visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_SAMPLES, options.samples);
  GLFWwindow* window =
      glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    return Status::FailedPrecondition("cannot create an OpenGL 3.3 core window: " +
                                      g_last_glfw_error);
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(options.vsync && options.visible ? 1 : 0);
  return std::unique_ptr<Window>(new GlfwWindow(window));
}

}  // namespace emotion::render
