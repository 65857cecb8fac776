// Reading feedback back from the JSON that FeedbackToJson writes (docs/coach.md), for programs
// that receive it from the server: the client's results view and emotionctl's report.
#pragma once

#include <string_view>

#include "emotion/feedback.h"

namespace emotion {

// Missing numbers and JSON nulls become NaN (the writer's "undefined"); an unknown body segment
// name or a document that is not feedback-shaped is refused with the reason.
Result<Feedback> FeedbackFromJson(std::string_view json);

}  // namespace emotion
