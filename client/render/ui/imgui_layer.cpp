#include "ui/imgui_layer.h"

#include <imgui.h>
#include <backends/imgui_impl_opengl3.h>

#include <filesystem>

namespace emotion::render {
namespace {

// ImGui 1.86 keeps keys in KeysDown[], indexed through io.KeyMap; ours are Key's indices.
void MapKeys(ImGuiIO& io) {
  io.KeyMap[ImGuiKey_Tab] = static_cast<int>(Key::kTab);
  io.KeyMap[ImGuiKey_LeftArrow] = static_cast<int>(Key::kLeft);
  io.KeyMap[ImGuiKey_RightArrow] = static_cast<int>(Key::kRight);
  io.KeyMap[ImGuiKey_UpArrow] = static_cast<int>(Key::kUp);
  io.KeyMap[ImGuiKey_DownArrow] = static_cast<int>(Key::kDown);
  io.KeyMap[ImGuiKey_Home] = static_cast<int>(Key::kHome);
  io.KeyMap[ImGuiKey_End] = static_cast<int>(Key::kEnd);
  io.KeyMap[ImGuiKey_Delete] = static_cast<int>(Key::kDelete);
  io.KeyMap[ImGuiKey_Backspace] = static_cast<int>(Key::kBackspace);
  io.KeyMap[ImGuiKey_Enter] = static_cast<int>(Key::kEnter);
  io.KeyMap[ImGuiKey_Escape] = static_cast<int>(Key::kEscape);
  io.KeyMap[ImGuiKey_Space] = static_cast<int>(Key::kSpace);
}

void CalmStyle() {
  ImGui::StyleColorsLight();
  ImGuiStyle& s = ImGui::GetStyle();
  s.WindowRounding = 8.0f;
  s.FrameRounding = 5.0f;
  s.GrabRounding = 5.0f;
  s.WindowBorderSize = 0.0f;
  s.WindowPadding = ImVec2(14, 12);
  s.ItemSpacing = ImVec2(8, 7);
  s.Colors[ImGuiCol_WindowBg] = ImVec4(0.97f, 0.98f, 0.99f, 0.86f);
  s.Colors[ImGuiCol_TitleBgActive] = ImVec4(0.45f, 0.62f, 0.92f, 1.0f);
  s.Colors[ImGuiCol_PlotHistogram] = ImVec4(0.30f, 0.70f, 0.45f, 1.0f);
}

}  // namespace

Result<std::unique_ptr<ImGuiLayer>> ImGuiLayer::Create(const std::string& font_path, float font_px) {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // the layout is ours, not remembered between runs
  MapKeys(io);
  std::error_code ec;
  if (!font_path.empty() && std::filesystem::exists(font_path, ec)) {
    io.Fonts->AddFontFromFileTTF(font_path.c_str(), font_px);
  } else {
    io.Fonts->AddFontDefault();
  }
  CalmStyle();
  if (!ImGui_ImplOpenGL3_Init("#version 330 core")) {
    ImGui::DestroyContext();
    return Status::FailedPrecondition("ImGui's OpenGL 3 back end did not start");
  }
  return std::unique_ptr<ImGuiLayer>(new ImGuiLayer());
}

ImGuiLayer::~ImGuiLayer() {
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext();
}

void ImGuiLayer::BeginFrame(const InputState& input, int window_w, int window_h, int fb_w, int fb_h,
                            double dt_s) {
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(static_cast<float>(window_w), static_cast<float>(window_h));
  if (window_w > 0 && window_h > 0) {
    io.DisplayFramebufferScale = ImVec2(static_cast<float>(fb_w) / static_cast<float>(window_w),
                                        static_cast<float>(fb_h) / static_cast<float>(window_h));
  }
  io.DeltaTime = dt_s > 0 ? static_cast<float>(dt_s) : 1.0f / 60.0f;
  io.MousePos = ImVec2(static_cast<float>(input.mouse_x), static_cast<float>(input.mouse_y));
  for (int i = 0; i < 3; ++i) io.MouseDown[i] = input.mouse_down[static_cast<std::size_t>(i)];
  io.MouseWheel = static_cast<float>(input.scroll_y);
  for (int k = 0; k < static_cast<int>(Key::kCount); ++k) io.KeysDown[k] = input.keys_down[static_cast<std::size_t>(k)];
  io.KeyCtrl = input.ctrl;
  io.KeyShift = input.shift;
  io.KeyAlt = input.alt;
  for (unsigned c : input.characters) io.AddInputCharacter(c);
  ImGui_ImplOpenGL3_NewFrame();
  ImGui::NewFrame();
}

void ImGuiLayer::EndFrame() {
  ImGui::Render();
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

bool ImGuiLayer::WantsMouse() const { return ImGui::GetIO().WantCaptureMouse; }

}  // namespace emotion::render
