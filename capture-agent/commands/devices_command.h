// `emotion-agent devices --source SPEC`: what a sensor source finds, for the person setting up.
// An Xsens port is configured as for streaming (the link rate negotiated, every MT's bus position
// read) and each sensor listed with its device id as the device gave it (8 hex digits for a 4-byte
// DeviceID, 16 for the MTi-600 series' 8-byte one) and the keys a sensor map names it by. SlimeVR
// trackers are listened to for a while, pinged, and listed with their link's latency and loss.
#pragma once

#include <chrono>
#include <ostream>
#include <string>
#include <vector>

#include "capture-agent/sources/slimevr/slimevr_source.h"
#include "capture-agent/sources/xsens/xsens_source.h"
#include "emotion/status.h"

namespace emotion::agent {

// Starts the source of `spec` (xsens:PORT or slimevr[:PORT]), waits `listen` for SlimeVR trackers
// to show up and answer pings (Xsens needs no wait: Start has asked everything), writes the
// listing to `out` and stops the source. Fails as the source's Start does, or for other sources.
Status ListSourceDevices(const std::string& spec, std::chrono::milliseconds listen,
                         std::ostream& out);

// The listing lines, from a started source.
void PrintXsensDevices(const XsensSource& source, std::ostream& out);
void PrintTrackers(const std::string& source, const std::vector<SlimeVrSource::Tracker>& trackers,
                   std::ostream& out);

}  // namespace emotion::agent
