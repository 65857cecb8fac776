#include "model/view.h"

#include <algorithm>
#include <cmath>

#include "scene/palette.h"

namespace emotion::render {

std::optional<Mode> ModeFromName(std::string_view name) {
  for (Mode m : kAllModes) {
    if (ModeName(m) == name) return m;
  }
  return std::nullopt;
}

std::string_view ModeName(Mode mode) {
  switch (mode) {
    case Mode::kCalibrate:
      return "calibrate";
    case Mode::kExpert:
      return "expert";
    case Mode::kLive:
      return "live";
    case Mode::kPlayback:
      return "playback";
    case Mode::kResults:
      return "results";
  }
  return "playback";
}

std::string_view ModeTitle(Mode mode) {
  switch (mode) {
    case Mode::kCalibrate:
      return "Calibrate";
    case Mode::kExpert:
      return "Expert playback";
    case Mode::kLive:
      return "Live";
    case Mode::kPlayback:
      return "Player playback";
    case Mode::kResults:
      return "Results";
  }
  return "";
}

std::optional<GuideLayout> GuideLayoutFromName(std::string_view name) {
  if (name == "beside") return GuideLayout::kBeside;
  if (name == "overlay") return GuideLayout::kOverlay;
  if (name == "off") return GuideLayout::kOff;
  return std::nullopt;
}

std::string_view GuideLayoutName(GuideLayout layout) {
  switch (layout) {
    case GuideLayout::kBeside:
      return "beside";
    case GuideLayout::kOverlay:
      return "overlay";
    case GuideLayout::kOff:
      return "off";
  }
  return "beside";
}

std::vector<std::string> WorstSegmentSentences(
    const std::array<SegmentError, kSegmentCount>& errors, std::size_t count) {
  std::vector<Segment> off;
  for (Segment s : kAllSegments) {
    const SegmentError& e = errors[Index(s)];
    if (e.weighed && !e.within) off.push_back(s);
  }
  std::stable_sort(off.begin(), off.end(), [&](Segment a, Segment b) {
    return errors[Index(a)].error_deg > errors[Index(b)].error_deg;
  });
  if (off.size() > count) off.resize(count);
  std::vector<std::string> out;
  for (Segment s : off) {
    const double deg = errors[Index(s)].error_deg;
    const long rounded = std::isfinite(deg) ? std::lround(deg) : 180;
    out.push_back(std::string(SegmentSpokenName(s)) + " " + std::to_string(rounded) +
                  (rounded == 1 ? " degree off" : " degrees off"));
  }
  return out;
}

SceneFrame BuildSceneFrame(const ViewState& view, const SceneSettings& settings,
                           const BodyDimensions& body) {
  SceneFrame frame;
  frame.camera = settings.camera;
  const bool show_expert = view.expert && settings.guide != GuideLayout::kOff;
  const bool beside = show_expert && view.player && settings.guide == GuideLayout::kBeside;
  const glm::vec3 expert_offset =
      beside ? glm::vec3(0.0f, settings.guide_offset_m, 0.0f) : glm::vec3(0.0f);
  if (view.player) {
    AvatarDraw player;
    player.placement = PlaceAvatar(*view.player, body);
    for (Segment s : kAllSegments) {
      glm::vec3 c = kPlayerColour;
      if (!view.player_worn.Has(s)) {
        c = kUnwornColour;
      } else if (view.errors) {
        const SegmentError& e = (*view.errors)[Index(s)];
        c = SegmentErrorColour(e.error_deg, view.tolerance_deg, e.weighed);
      }
      player.colours[Index(s)] = glm::vec4(c, 1.0f);
    }
    frame.avatars.push_back(player);
  }
  if (show_expert) {
    AvatarDraw expert;
    expert.placement = PlaceAvatar(*view.expert, body, expert_offset);
    const float alpha =
        (view.player && settings.guide == GuideLayout::kOverlay) ? kExpertOverlayAlpha : 1.0f;
    expert.colours.fill(glm::vec4(kExpertColour, alpha));
    frame.avatars.push_back(expert);
  }
  // Keep the camera on the middle of what is shown.
  if (beside) frame.camera.target.y += 0.5f * settings.guide_offset_m;
  return frame;
}

}  // namespace emotion::render
