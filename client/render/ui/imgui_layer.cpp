#include "ui/imgui_layer.h"

#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <utility>

#include "gl/gl.h"

namespace emotion::render {
namespace {

constexpr std::array<float, 4> kTextScale = {1.0f, 1.3f, 1.45f, 1.6f};  // by TextSize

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

Result<std::unique_ptr<ImGuiLayer>> ImGuiLayer::Create(const std::string& font_path,
                                                       float font_px) {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // the layout is ours, not remembered between runs
  MapKeys(io);
  std::error_code ec;
  const bool have_font = !font_path.empty() && std::filesystem::exists(font_path, ec);
  // Lines are drawn as polygons with soft edges, not from the atlas's baked line textures, which
  // need filtered sampling.
  io.Fonts->Flags |= ImFontAtlasFlags_NoBakedLines;
  for (const float scale : kTextScale) {
    ImFontConfig config;
    config.OversampleH = 1;
    config.OversampleV = 1;
    config.PixelSnapH = true;
    config.SizePixels = font_px * scale;
    if (have_font) {
      io.Fonts->AddFontFromFileTTF(font_path.c_str(), font_px * scale, &config);
    } else {
      io.Fonts->AddFontDefault(&config);
    }
  }
  CalmStyle();
  ImGui::GetStyle().AntiAliasedLinesUseTex = false;
  if (!ImGui_ImplOpenGL3_Init("#version 330 core") || !ImGui_ImplOpenGL3_CreateDeviceObjects()) {
    ImGui::DestroyContext();
    return Status::FailedPrecondition("ImGui's OpenGL 3 back end did not start");
  }
  // The back end made the atlas texture with linear filtering; the glyphs need none (above).
  const auto atlas = static_cast<GLuint>(reinterpret_cast<std::uintptr_t>(io.Fonts->TexID));
  glBindTexture(GL_TEXTURE_2D, atlas);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, 0);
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
  for (int k = 0; k < static_cast<int>(Key::kCount); ++k)
    io.KeysDown[k] = input.keys_down[static_cast<std::size_t>(k)];
  io.KeyCtrl = input.ctrl;
  io.KeyShift = input.shift;
  io.KeyAlt = input.alt;
  for (unsigned c : input.characters) io.AddInputCharacter(c);
  ImGui_ImplOpenGL3_NewFrame();
  ImGui::NewFrame();
}

bool ImGuiLayer::EndFrame() {
  ImGui::Render();
  // Everything the back end draws from: vertices, indices and each command's clip rectangle,
  // texture and range.
  const ImDrawData* data = ImGui::GetDrawData();
  next_.clear();
  auto append = [this](const void* bytes, std::size_t size) {
    const auto* b = static_cast<const std::byte*>(bytes);
    next_.insert(next_.end(), b, b + size);
  };
  append(&data->DisplayPos, sizeof data->DisplayPos);
  append(&data->DisplaySize, sizeof data->DisplaySize);
  append(&data->FramebufferScale, sizeof data->FramebufferScale);
  for (int i = 0; i < data->CmdListsCount; ++i) {
    const ImDrawList* list = data->CmdLists[i];
    append(list->VtxBuffer.Data,
           static_cast<std::size_t>(list->VtxBuffer.Size) * sizeof(ImDrawVert));
    append(list->IdxBuffer.Data,
           static_cast<std::size_t>(list->IdxBuffer.Size) * sizeof(ImDrawIdx));
    for (const ImDrawCmd& cmd : list->CmdBuffer) {
      append(&cmd.ClipRect, sizeof cmd.ClipRect);
      append(&cmd.TextureId, sizeof cmd.TextureId);
      append(&cmd.VtxOffset, sizeof cmd.VtxOffset);
      append(&cmd.IdxOffset, sizeof cmd.IdxOffset);
      append(&cmd.ElemCount, sizeof cmd.ElemCount);
      append(&cmd.UserCallback, sizeof cmd.UserCallback);
    }
  }
  const bool changed = next_ != last_;
  std::swap(next_, last_);
  return changed;
}

void ImGuiLayer::Draw() { ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData()); }

void PushTextSize(TextSize size) {
  ImGui::PushFont(ImGui::GetIO().Fonts->Fonts[static_cast<int>(size)]);
}

void PopTextSize() { ImGui::PopFont(); }

bool ImGuiLayer::WantsMouse() const { return ImGui::GetIO().WantCaptureMouse; }

}  // namespace emotion::render
