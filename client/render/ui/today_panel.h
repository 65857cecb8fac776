// The today screen's panels (docs/client.md, "Today"): the programme with a Start button per
// routine, End session while it runs, and the rating dialog after it. Immediate mode, called by
// DrawPanels.
#pragma once

#include "model/today.h"

namespace emotion::render {

// The programme, over the whole window.
void TodayPanel(TodayState& today, TodayPress& press, float width, float height);
// While the session runs: End session, in the bottom right corner.
void EndSessionButton(const TodayState& today, TodayPress& press, float width, float height);
// After it: how hard it felt (Borg CR10) and pain (0 to 10), Save or Not now.
void RatingDialog(TodayState& today, TodayPress& press, float width, float height);

}  // namespace emotion::render
