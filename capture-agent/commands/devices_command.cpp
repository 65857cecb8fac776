#include "capture-agent/commands/devices_command.h"

#include <cstdio>
#include <thread>

#include "capture-agent/sources/spec_options.h"
#include "emotion/mutex.h"

namespace emotion::agent {
namespace {

// Takes nothing but the source's notices, which the listing shows as they come.
class NoticeSink final : public SampleSink {
 public:
  explicit NoticeSink(std::ostream& out) : out_(&out) {}
  void OnSamples(std::span<const SensorSample>, bool) override {}
  void OnDropped(const std::string&, const std::string&) override {}
  void OnHealth(const SensorHealth&) override {}
  void OnNotice(const std::string& text) override {
    MutexLock lock(mu_);
    *out_ << "  (" << text << ")\n";
  }
  // The source's threads and the caller both write to the stream.
  Mutex& mu() ABSL_LOCK_RETURNED(mu_) { return mu_; }

 private:
  Mutex mu_;
  std::ostream* out_ ABSL_PT_GUARDED_BY(mu_);
};

std::string Format(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

void PrintXsensDevices(const XsensSource& source, std::ostream& out) {
  out << source.Describe() << ": " << source.device_summary() << "\n";
  for (const XsensSource::Sensor& s : source.sensors()) {
    out << "  ";
    if (!s.position.empty())
      out << "bus " << s.position.substr(std::string("xsens:bus").size()) << "  ";
    out << s.id << " (" << s.id_bytes << "-byte DeviceID)  key " << s.key;
    if (!s.position.empty()) out << " or " << s.position;
    out << "\n";
  }
}

void PrintTrackers(const std::string& source, const std::vector<SlimeVrSource::Tracker>& trackers,
                   std::ostream& out) {
  out << source << ": " << trackers.size() << (trackers.size() == 1 ? " tracker" : " trackers")
      << "\n";
  for (const SlimeVrSource::Tracker& t : trackers) {
    out << "  " << t.id;
    if (!t.has_mac)
      out << " (no MAC: known by its address)";
    else
      out << " from " << t.address;
    out << "  firmware " << (t.firmware.empty() ? "unknown" : t.firmware) << " (protocol "
        << t.protocol << ")";
    if (t.lost) out << "  LOST";
    out << "\n    sensors";
    if (t.sensors.empty()) out << " none yet";
    for (std::size_t i = 0; i < t.sensors.size(); ++i)
      out << (i ? ", " : " ") << static_cast<int>(t.sensors[i]);
    out << "  battery " << (t.battery < 0 ? "?" : Format("%.0f %%", t.battery * 100.0));
    out << "  signal " << (t.signal_dbm == 0 ? "?" : std::to_string(t.signal_dbm) + " dBm");
    out << "\n    latency "
        << (t.latency_ms > 0 ? Format("%.1f ms", t.latency_ms) + " round trip" : std::string("?"));
    const std::uint64_t settled = t.pings_answered + t.pings_lost;
    out << "  packet loss "
        << (t.pings_sent == 0
                ? std::string("?")
                : Format("%.0f %%", t.packet_loss * 100.0) + " of the last " +
                      std::to_string(std::min<std::uint64_t>(settled, SlimeVrSource::kPingWindow)) +
                      " pings");
    out << "  (" << t.pings_sent << " pings sent, " << t.pings_answered << " answered, "
        << t.pings_lost << " lost)\n";
    for (std::uint8_t s : t.sensors)
      out << "    key slimevr:" << t.id << "/" << static_cast<int>(s) << "\n";
  }
}

Status ListSourceDevices(const std::string& spec, std::chrono::milliseconds listen,
                         std::ostream& out) {
  const std::size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  NoticeSink sink(out);
  if (kind == "xsens") {
    Result<XsensOptions> o =
        ParseXsensOptions(colon == std::string::npos ? "" : spec.substr(colon + 1));
    if (!o.ok()) return o.status();
    XsensSource source(*o);
    if (Status s = source.Start(sink); !s.ok()) return s;
    {
      MutexLock lock(sink.mu());
      PrintXsensDevices(source, out);
    }
    source.Stop();
    return Status::Ok();
  }
  if (kind == "slimevr") {
    Result<SlimeVrOptions> o =
        ParseSlimeVrOptions(colon == std::string::npos ? "" : spec.substr(colon));
    if (!o.ok()) return o.status();
    SlimeVrSource source(*o);
    if (Status s = source.Start(sink); !s.ok()) return s;
    {
      MutexLock lock(sink.mu());
      out << source.Describe() << ": listening " << Format("%.1f", listen.count() / 1000.0)
          << " s for trackers (stop SlimeVR's own server first)\n";
      out.flush();
    }
    std::this_thread::sleep_for(listen);  // the trackers' time to handshake and answer pings
    const std::vector<SlimeVrSource::Tracker> trackers = source.trackers();
    source.Stop();
    MutexLock lock(sink.mu());
    PrintTrackers(source.Describe(), trackers, out);
    return Status::Ok();
  }
  return Status::InvalidArgument("devices --source takes xsens:PORT or slimevr[:PORT], not '" +
                                 spec + "'");
}

}  // namespace emotion::agent
