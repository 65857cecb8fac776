// Where the capture agent serves its local pose stream (agent.proto) unless told otherwise, and
// where the rendering client on the same PC looks for it: `emotion-agent --local-listen` and
// `emotion-client --agent` default to the same address.
#pragma once

namespace emotion::client {

inline constexpr const char* kDefaultLocalPoseAddress = "127.0.0.1:50052";

}  // namespace emotion::client
