// The live view's event stream: each event of the server's Watch stream as one Server-Sent Event
// for the browser's script (assets.cpp, LiveScript). Frame events carry joint points, not
// quaternions, so the browser draws lines and does no kinematics: the forward kinematics is the
// one in common/ (skeleton.h), the same as the rendering client's.
#pragma once

#include <string>

#include "emotion/skeleton.h"
#include "emotion/v1/sessions.pb.h"

namespace emotion::web {

// "event: frame\ndata: {...}\n\n" and so on (docs/portal.md, "Live"); empty for an event the view
// does not show (sensor reports). A player frame whose pose does not check out is left out, never
// drawn wrong; an expert frame that does not drops its event.
std::string EncodeLiveEvent(const v1::WatchEvent& event, const BodyDimensions& body);

// The last event of a stream: why it ended, for the page to say.
std::string EncodeLiveEnd(const std::string& message);

// A JSON string literal of `text`, quotes included.
std::string JsonString(const std::string& text);

}  // namespace emotion::web
