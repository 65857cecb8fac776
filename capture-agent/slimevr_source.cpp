#include "slimevr_source.h"

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <functional>
#include <map>
#include <set>

#include "options.h"
#include "slimevr.h"

namespace emotion::agent {
namespace asio = boost::asio;
using asio::ip::udp;
using Clock = std::chrono::steady_clock;

Result<SlimeVrOptions> ParseSlimeVrOptions(const std::string& rest) {
  SlimeVrOptions o;
  Result<SpecOptions> parsed = ParseSpecOptions(rest, '?', '&');
  if (!parsed.ok()) return parsed.status();
  std::string where = parsed->head;
  if (!where.empty() && where[0] == ':') where = where.substr(1);
  if (!where.empty()) {
    std::string port = where;
    const std::size_t colon = where.rfind(':');
    if (colon != std::string::npos) {
      o.address = where.substr(0, colon);
      port = where.substr(colon + 1);
    }
    Result<long> n = ParseIntOption("port", port);
    if (!n.ok() || *n < 0 || *n > 65535) return Status::InvalidArgument("slimevr: port '" + port + "' is not 0..65535");
    o.port = static_cast<std::uint16_t>(*n);
  }
  for (const auto& [key, value] : parsed->options) {
    Result<long> n = ParseIntOption(key, value);
    if (!n.ok()) return n.status();
    if (key == "timeout_ms" && *n >= 50 && *n <= 60000) o.timeout_ms = static_cast<int>(*n);
    else if (key == "heartbeat_ms" && *n >= 20 && *n <= 10000) o.heartbeat_ms = static_cast<int>(*n);
    else return Status::InvalidArgument("slimevr: option " + key + "=" + value + " is unknown or out of range");
  }
  return o;
}

struct SlimeVrSource::Server {
  struct Tracker {
    std::string mac;  // "aa:bb:cc:dd:ee:ff"
    std::uint64_t last_number = 0;
    bool have_number = false;
    Clock::time_point last_seen;
    bool timed_out = false;
    std::set<std::uint8_t> sensors;
    float battery = -1;
    int signal_dbm = 0;
    std::string Key(std::uint8_t sensor) const { return "slimevr:" + mac + "/" + std::to_string(sensor); }
  };

  asio::io_context io;
  udp::socket socket{io};
  asio::steady_timer timer{io};
  udp::endpoint from;
  std::array<std::uint8_t, slimevr::kMaxDatagram + 1> buffer{};
  std::map<udp::endpoint, Tracker> trackers;
  std::set<udp::endpoint> unknown_reported;
  SampleSink* sink = nullptr;
  SlimeVrOptions options;
  std::function<void(std::string)> set_trouble;  // the source's status-line text

  void UpdateTrouble() {
    std::vector<std::string> lost;
    for (const auto& [endpoint, t] : trackers) {
      if (t.timed_out) lost.push_back(t.mac);
    }
    std::string text;
    for (std::size_t i = 0; i < lost.size() && i < 3; ++i) text += (i ? ", " : "") + lost[i];
    if (lost.size() > 3) text += " and " + std::to_string(lost.size() - 3) + " more";
    if (!lost.empty()) text = (lost.size() == 1 ? "tracker " : "trackers ") + text + " lost";
    set_trouble(std::move(text));
  }

  void Back(Tracker& t, const std::string& how) {
    if (!t.timed_out) return;
    t.timed_out = false;
    UpdateTrouble();  // before the notice: whoever hears it sees the status already changed
    sink->OnNotice("slimevr: tracker " + t.mac + " is back" + how);
  }

  void Send(const udp::endpoint& to, const std::vector<std::uint8_t>& bytes) {
    boost::system::error_code ec;
    socket.send_to(asio::buffer(bytes), to, 0, ec);  // a lost reply is re-requested by the tracker
  }

  void Receive() {
    socket.async_receive_from(asio::buffer(buffer), from, [this](const boost::system::error_code& ec, std::size_t n) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec) OnDatagram(std::span<const std::uint8_t>(buffer.data(), n), Clock::now());
      Receive();
    });
  }

  void Health(const Tracker& t) {
    for (std::uint8_t s : t.sensors) sink->OnHealth({t.Key(s), t.battery, t.signal_dbm});
  }

  void OnDatagram(std::span<const std::uint8_t> bytes, Clock::time_point arrival) {
    const std::string who = from.address().to_string() + ":" + std::to_string(from.port());
    Result<std::vector<slimevr::Packet>> packets = slimevr::Parse(bytes);
    auto it = trackers.find(from);
    if (!packets.ok()) {
      sink->OnDropped(it == trackers.end() ? "slimevr:" + who : "slimevr:" + it->second.mac, packets.status().message());
      return;
    }
    if (packets->empty()) return;
    const slimevr::Packet& first = packets->front();
    if (const auto* h = std::get_if<slimevr::Handshake>(&first.body)) {
      Send(from, slimevr::HandshakeReply());
      const std::string mac = h->MacText();
      // A tracker that restarted comes back from a new port: it is the same tracker, moved.
      bool moved = false, was_lost = false;
      for (auto other = trackers.begin(); other != trackers.end();) {
        if (other->first != from && other->second.mac == mac) {
          moved = true;
          was_lost |= other->second.timed_out;
          other = trackers.erase(other);
        } else {
          ++other;
        }
      }
      Tracker& t = trackers[from];
      const bool fresh = !moved && (t.mac.empty() || t.mac != mac);
      t.mac = mac;
      t.have_number = false;  // a handshake starts the tracker's numbering again
      t.last_seen = arrival;
      t.timed_out |= was_lost;
      Back(t, moved ? ", now from " + who : " (handshake again)");
      if (moved && !was_lost) sink->OnNotice("slimevr: tracker " + t.mac + " now sends from " + who);
      if (fresh) {
        sink->OnNotice("slimevr: tracker " + t.mac + " connected from " + who + " (firmware " +
                       (h->firmware.empty() ? "unknown" : h->firmware) + ", protocol " +
                       std::to_string(h->protocol_version) + ")");
      }
      return;
    }
    if (it == trackers.end()) {
      if (unknown_reported.insert(from).second) {
        sink->OnNotice("slimevr: packets from " + who + " before its handshake; waiting for it to handshake again");
      }
      return;
    }
    Tracker& t = it->second;
    const auto rotation_key = [&](const slimevr::Packet& p) {
      const auto* r = std::get_if<slimevr::Rotation>(&p.body);
      return r ? t.Key(r->sensor_id) : "slimevr:" + t.mac;
    };
    // Packet numbers grow per tracker; 0 is a restart. Anything else not above the last one is a
    // duplicate or arrived late: its data is older than what we already have. After a time out
    // the numbering may have restarted unheard, so whatever comes first is taken.
    if (t.have_number && !t.timed_out && first.number != 0 && first.number <= t.last_number) {
      sink->OnDropped(rotation_key(first), "packet " + std::to_string(first.number) + " after " +
                                               std::to_string(t.last_number) + " (late or duplicate)");
      return;
    }
    t.last_number = first.number;
    t.have_number = true;
    t.last_seen = arrival;
    Back(t, "");
    std::vector<SensorSample> samples;
    for (const slimevr::Packet& p : *packets) {
      if (const auto* r = std::get_if<slimevr::Rotation>(&p.body)) {
        if (r->data_type != 1) continue;  // correction data is not an orientation of the body
        t.sensors.insert(r->sensor_id);
        Result<Quat> q = CheckedUnit(r->orientation);
        if (!q.ok()) {
          sink->OnDropped(t.Key(r->sensor_id), q.status().message());
          continue;
        }
        samples.push_back({t.Key(r->sensor_id), "", *q, arrival});
      } else if (const auto* s = std::get_if<slimevr::SensorInfo>(&p.body)) {
        Send(from, slimevr::SensorInfoAck(s->sensor_id, s->status));
        if (t.sensors.insert(s->sensor_id).second) {
          sink->OnNotice("slimevr: tracker " + t.mac + " sensor " + std::to_string(s->sensor_id) +
                         (s->status == 1 ? " ready" : s->status == 2 ? " reports an error" : " offline"));
        }
      } else if (const auto* b = std::get_if<slimevr::Battery>(&p.body)) {
        if (std::isfinite(b->level)) t.battery = std::clamp(b->level, 0.0f, 1.0f);
        Health(t);
      } else if (const auto* sig = std::get_if<slimevr::Signal>(&p.body)) {
        t.signal_dbm = sig->rssi;
        Health(t);
      } else if (const auto* ping = std::get_if<slimevr::Ping>(&p.body)) {
        Send(from, slimevr::PingEcho(ping->id));
      }
    }
    for (std::size_t i = 0; i < samples.size(); ++i) {
      sink->OnSamples(std::span<const SensorSample>(&samples[i], 1), false);
    }
  }

  void Tick() {
    timer.expires_after(std::chrono::milliseconds(options.heartbeat_ms));
    timer.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      const auto now = Clock::now();
      for (auto& [endpoint, t] : trackers) {
        Send(endpoint, slimevr::HeartbeatToTracker());
        if (!t.timed_out && now - t.last_seen > std::chrono::milliseconds(options.timeout_ms)) {
          t.timed_out = true;
          UpdateTrouble();
          std::string sensors;
          for (std::uint8_t s : t.sensors) sensors += (sensors.empty() ? "" : ", ") + std::to_string(s);
          sink->OnNotice("slimevr: tracker " + t.mac + " timed out (sensors " + (sensors.empty() ? "none" : sensors) +
                         "): nothing for " + std::to_string(options.timeout_ms) + " ms; lost until it sends again");
        }
      }
      Tick();
    });
  }
};

SlimeVrSource::SlimeVrSource(SlimeVrOptions options) : options_(std::move(options)) {}
SlimeVrSource::~SlimeVrSource() { Stop(); }

std::string SlimeVrSource::Describe() const {
  return "slimevr:" + options_.address + ":" + std::to_string(bound_port_ ? bound_port_ : options_.port);
}

Status SlimeVrSource::Start(SampleSink& sink) {
  Stop();
  server_ = std::make_unique<Server>();
  Server& s = *server_;
  s.sink = &sink;
  s.options = options_;
  s.set_trouble = [this](std::string text) {
    std::lock_guard lock(mu_);
    trouble_ = std::move(text);
  };
  s.set_trouble("");
  boost::system::error_code ec;
  const asio::ip::address address = asio::ip::make_address(options_.address, ec);
  if (ec) return Status::InvalidArgument("slimevr: '" + options_.address + "' is not an IP address");
  const udp::endpoint at(address, options_.port);
  s.socket.open(at.protocol(), ec);
  if (!ec) s.socket.set_option(asio::socket_base::broadcast(true), ec);
  if (!ec) s.socket.bind(at, ec);
  if (ec) {
    server_.reset();
    return Status::Io("slimevr: cannot listen on UDP " + options_.address + ":" + std::to_string(options_.port) + ": " +
                      ec.message());
  }
  bound_port_ = s.socket.local_endpoint().port();
  s.Receive();
  s.Tick();
  thread_ = std::thread([&s] { s.io.run(); });
  return Status::Ok();
}

std::string SlimeVrSource::Trouble() const {
  std::lock_guard lock(mu_);
  return trouble_;
}

void SlimeVrSource::Stop() {
  if (server_) server_->io.stop();
  if (thread_.joinable()) thread_.join();
  server_.reset();
}

}  // namespace emotion::agent
