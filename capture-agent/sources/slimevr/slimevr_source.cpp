#include "capture-agent/sources/slimevr/slimevr_source.h"

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "capture-agent/sources/slimevr/slimevr.h"
#include "capture-agent/sources/spec_options.h"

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
    if (!n.ok() || *n < 0 || *n > 65535)
      return Status::InvalidArgument("slimevr: port '" + port + "' is not 0..65535");
    o.port = static_cast<std::uint16_t>(*n);
  }
  for (const auto& [key, value] : parsed->options) {
    Result<long> n = ParseIntOption(key, value);
    if (!n.ok()) return n.status();
    if (key == "timeout_ms" && *n >= 50 && *n <= 60000)
      o.timeout_ms = static_cast<int>(*n);
    else if (key == "heartbeat_ms" && *n >= 20 && *n <= 10000)
      o.heartbeat_ms = static_cast<int>(*n);
    else if (key == "ping_ms" && *n >= 20 && *n <= 10000)
      o.ping_ms = static_cast<int>(*n);
    else
      return Status::InvalidArgument("slimevr: option " + key + "=" + value +
                                     " is unknown or out of range");
  }
  return o;
}

struct SlimeVrSource::Server {
  struct Ping {
    std::int32_t id;
    Clock::time_point sent;
  };
  struct Board {
    std::string id;  // the MAC, "aa:bb:cc:dd:ee:ff", or the address when the tracker sends none
    bool has_mac = false;
    std::string address;
    std::string firmware;
    int protocol = 0;
    std::uint64_t last_number = 0;
    bool have_number = false;
    Clock::time_point last_seen;
    bool timed_out = false;
    std::set<std::uint8_t> sensors;
    float battery = -1;
    int signal_dbm = 0;
    std::deque<Ping> pending;   // sent, neither answered nor lost yet; oldest first
    std::deque<float> settled;  // the last kPingWindow pings: round trip in ms, negative when lost
    std::uint64_t pings_sent = 0, pings_answered = 0, pings_lost = 0;
    float latency_ms = 0, packet_loss = 0;
    std::string Key(std::uint8_t sensor) const {
      return "slimevr:" + id + "/" + std::to_string(sensor);
    }
  };
  // Pings outstanding per tracker beyond which the oldest counts as lost, however young: only a
  // ping interval far below the time-out gets there.
  static constexpr std::size_t kMaxPendingPings = 64;

  asio::io_context io;
  udp::socket socket{io};
  asio::steady_timer timer{io};
  asio::steady_timer ping_timer{io};
  udp::endpoint from;
  std::array<std::uint8_t, slimevr::kMaxDatagram + 1> buffer{};
  std::map<udp::endpoint, Board> trackers;
  std::set<udp::endpoint> unknown_reported;
  SampleSink* sink = nullptr;
  SlimeVrOptions options;
  // Ping ids count up from a random start, so echoes of an earlier run's pings do not match.
  std::uint32_t next_ping_id = 0;
  std::function<void(std::string)> set_trouble;  // the source's status-line text
  std::function<void(std::vector<SlimeVrSource::Tracker>)> set_trackers;  // the source's snapshot

  static std::string AddressText(const udp::endpoint& e) {
    const std::string a = e.address().to_string();
    return (e.address().is_v6() ? "[" + a + "]" : a) + ":" + std::to_string(e.port());
  }

  void UpdateTrouble() {
    std::vector<std::string> lost;
    for (const auto& [endpoint, t] : trackers) {
      if (t.timed_out) lost.push_back(t.id);
    }
    std::string text;
    for (std::size_t i = 0; i < lost.size() && i < 3; ++i) text += (i ? ", " : "") + lost[i];
    if (lost.size() > 3) text += " and " + std::to_string(lost.size() - 3) + " more";
    if (!lost.empty()) text = (lost.size() == 1 ? "tracker " : "trackers ") + text + " lost";
    set_trouble(std::move(text));
  }

  void Publish() {
    std::vector<SlimeVrSource::Tracker> out;
    for (const auto& [endpoint, t] : trackers) {
      SlimeVrSource::Tracker s;
      s.id = t.id;
      s.has_mac = t.has_mac;
      s.address = t.address;
      s.firmware = t.firmware;
      s.protocol = t.protocol;
      s.sensors.assign(t.sensors.begin(), t.sensors.end());
      s.lost = t.timed_out;
      s.battery = t.battery;
      s.signal_dbm = t.signal_dbm;
      s.latency_ms = t.latency_ms;
      s.packet_loss = t.packet_loss;
      s.pings_sent = t.pings_sent;
      s.pings_answered = t.pings_answered;
      s.pings_lost = t.pings_lost;
      out.push_back(std::move(s));
    }
    set_trackers(std::move(out));
  }

  void Back(Board& t, const std::string& how) {
    if (!t.timed_out) return;
    t.timed_out = false;
    UpdateTrouble();  // before the notice: whoever hears it sees the status already changed
    sink->OnNotice("slimevr: tracker " + t.id + " is back" + how);
  }

  void Send(const udp::endpoint& to, const std::vector<std::uint8_t>& bytes) {
    boost::system::error_code ec;
    socket.send_to(asio::buffer(bytes), to, 0, ec);  // a lost reply is re-requested by the tracker
  }

  void Receive() {
    socket.async_receive_from(
        asio::buffer(buffer), from, [this](const boost::system::error_code& ec, std::size_t n) {
          if (ec == asio::error::operation_aborted) return;
          if (!ec) OnDatagram(std::span<const std::uint8_t>(buffer.data(), n), Clock::now());
          Receive();
        });
  }

  void Health(const Board& t) {
    for (std::uint8_t s : t.sensors) {
      SensorHealth h;
      h.sensor = t.Key(s);
      h.battery = t.battery;
      h.signal_dbm = t.signal_dbm;
      h.latency_ms = t.latency_ms;
      h.packet_loss = t.packet_loss;
      sink->OnHealth(h);
    }
  }

  // A ping answered (`round_trip_ms` >= 0) or lost (negative): latency and loss over the window.
  void Settle(Board& t, float round_trip_ms) {
    t.settled.push_back(round_trip_ms);
    if (t.settled.size() > SlimeVrSource::kPingWindow) t.settled.pop_front();
    std::vector<float> answered;
    for (float r : t.settled) {
      if (r >= 0) answered.push_back(r);
    }
    t.packet_loss = static_cast<float>(t.settled.size() - answered.size()) /
                    static_cast<float>(t.settled.size());
    t.latency_ms = 0;
    if (!answered.empty()) {
      std::sort(answered.begin(), answered.end());
      const std::size_t mid = answered.size() / 2;
      t.latency_ms = answered.size() % 2 ? answered[mid] : (answered[mid - 1] + answered[mid]) / 2;
    }
    Health(t);
  }

  void OnPingEcho(Board& t, std::int32_t id, Clock::time_point arrival) {
    for (auto p = t.pending.begin(); p != t.pending.end(); ++p) {
      if (p->id != id) continue;
      // Never 0, which means unknown: a loopback round trip still takes some microseconds.
      const float ms =
          std::max(0.001f, std::chrono::duration<float, std::milli>(arrival - p->sent).count());
      t.pending.erase(p);
      ++t.pings_answered;
      Settle(t, ms);
      return;
    }
    // Not one of ours, or answered after it was counted lost: nothing to time, and never echoed
    // (an echo of an echo would bounce between the two for ever).
  }

  void OnDatagram(std::span<const std::uint8_t> bytes, Clock::time_point arrival) {
    const std::string who = AddressText(from);
    Result<std::vector<slimevr::Packet>> packets = slimevr::Parse(bytes);
    auto it = trackers.find(from);
    if (!packets.ok()) {
      sink->OnDropped(it == trackers.end() ? "slimevr:" + who : "slimevr:" + it->second.id,
                      packets.status().message());
      return;
    }
    if (packets->empty()) return;
    const slimevr::Packet& first = packets->front();
    if (const auto* h = std::get_if<slimevr::Handshake>(&first.body)) {
      OnHandshake(*h, who, arrival);
      return;
    }
    if (it == trackers.end()) {
      if (unknown_reported.insert(from).second) {
        sink->OnNotice("slimevr: packets from " + who +
                       " before its handshake; waiting for it to handshake again");
      }
      return;
    }
    Board& t = it->second;
    if (const auto* ping = std::get_if<slimevr::Ping>(&first.body); ping && first.numbered) {
      // The echo of our ping carries our packet number (0) or the tracker's own: it takes no part
      // in the ordering of the tracker's packets.
      OnPingEcho(t, ping->id, arrival);
      t.last_seen = arrival;
      Back(t, "");
      return;
    }
    const auto rotation_key = [&](const slimevr::Packet& p) {
      const auto* r = std::get_if<slimevr::Rotation>(&p.body);
      return r ? t.Key(r->sensor_id) : "slimevr:" + t.id;
    };
    // Packet numbers grow per tracker; 0 is a restart. Anything else not above the last one is a
    // duplicate or arrived late: its data is older than what we already have. After a time out
    // the numbering may have restarted unheard, so whatever comes first is taken.
    if (t.have_number && !t.timed_out && first.number != 0 && first.number <= t.last_number) {
      sink->OnDropped(rotation_key(first), "packet " + std::to_string(first.number) + " after " +
                                               std::to_string(t.last_number) +
                                               " (late or duplicate)");
      return;
    }
    t.last_number = first.number;
    t.have_number = true;
    t.last_seen = arrival;
    Back(t, "");
    std::vector<SensorSample> samples;
    for (const slimevr::Packet& p : *packets) {
      if (const auto* r = std::get_if<slimevr::Rotation>(&p.body)) {
        // Taken whether or not the sensor has sent its sensor info: trackers send rotations as
        // soon as they are connected.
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
          sink->OnNotice("slimevr: tracker " + t.id + " sensor " + std::to_string(s->sensor_id) +
                         (s->status == 1   ? " ready"
                          : s->status == 2 ? " reports an error"
                                           : " offline"));
        }
      } else if (const auto* b = std::get_if<slimevr::Battery>(&p.body)) {
        if (std::isfinite(b->level)) t.battery = std::clamp(b->level, 0.0f, 1.0f);
        Health(t);
      } else if (const auto* sig = std::get_if<slimevr::Signal>(&p.body)) {
        t.signal_dbm = sig->rssi;
        Health(t);
      }
    }
    for (std::size_t i = 0; i < samples.size(); ++i) {
      sink->OnSamples(std::span<const SensorSample>(&samples[i], 1), false);
    }
  }

  void OnHandshake(const slimevr::Handshake& h, const std::string& who, Clock::time_point arrival) {
    Send(from, slimevr::HandshakeReply());
    // Without a MAC (old firmware sends none, or zeros) the address is all that tells trackers
    // apart, as in SlimeVR's server; such a tracker keeps it, as its firmware listens on a fixed
    // port.
    const bool has_mac = h.HasMac();
    const std::string id = has_mac ? h.MacText() : who;
    // A tracker that restarted may come back from a new port: it is the same tracker, moved.
    std::optional<Board> moved;
    if (has_mac) {
      for (auto other = trackers.begin(); other != trackers.end();) {
        if (other->first != from && other->second.has_mac && other->second.id == id) {
          moved = std::move(other->second);
          other = trackers.erase(other);
        } else {
          ++other;
        }
      }
    }
    const bool was_lost = moved && moved->timed_out;
    if (moved) {
      moved->pending.clear();  // sent to the old address: no answer will come
      trackers[from] = std::move(*moved);
    }
    Board& t = trackers[from];
    const bool fresh = !moved && t.id != id;
    if (fresh) t = Board{};
    t.id = id;
    t.has_mac = has_mac;
    t.address = who;
    t.firmware = h.firmware;
    t.protocol = h.protocol_version;
    t.have_number = false;  // a handshake starts the tracker's numbering again
    t.last_seen = arrival;
    Back(t, moved ? ", now from " + who : " (handshake again)");
    if (moved && !was_lost) sink->OnNotice("slimevr: tracker " + t.id + " now sends from " + who);
    if (fresh) {
      sink->OnNotice("slimevr: tracker " + t.id + " connected from " + who + " (firmware " +
                     (h.firmware.empty() ? "unknown" : h.firmware) + ", protocol " +
                     std::to_string(h.protocol_version) + ")" +
                     (has_mac ? "" : "; it sends no MAC, so it is known by its address"));
    }
    Publish();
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
          for (std::uint8_t s : t.sensors)
            sensors += (sensors.empty() ? "" : ", ") + std::to_string(s);
          sink->OnNotice("slimevr: tracker " + t.id + " timed out (sensors " +
                         (sensors.empty() ? "none" : sensors) + "): nothing for " +
                         std::to_string(options.timeout_ms) + " ms; lost until it sends again");
        }
      }
      Publish();
      Tick();
    });
  }

  // Every ping_ms: pings older than the time-out are lost, and each tracker gets a new one.
  void PingTick() {
    ping_timer.expires_after(std::chrono::milliseconds(options.ping_ms));
    ping_timer.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      const auto now = Clock::now();
      const auto deadline = std::chrono::milliseconds(options.timeout_ms);
      for (auto& [endpoint, t] : trackers) {
        while (!t.pending.empty() &&
               (now - t.pending.front().sent > deadline || t.pending.size() >= kMaxPendingPings)) {
          t.pending.pop_front();
          ++t.pings_lost;
          Settle(t, -1);
        }
        const auto id = static_cast<std::int32_t>(next_ping_id++);
        t.pending.push_back({id, now});
        ++t.pings_sent;
        Send(endpoint, slimevr::PingToTracker(id));
      }
      PingTick();
    });
  }
};

SlimeVrSource::SlimeVrSource(SlimeVrOptions options) : options_(std::move(options)) {}
SlimeVrSource::~SlimeVrSource() { Stop(); }

std::string SlimeVrSource::Describe() const {
  return "slimevr:" + options_.address + ":" +
         std::to_string(bound_port_ ? bound_port_ : options_.port);
}

Status SlimeVrSource::Start(SampleSink& sink) {
  Stop();
  server_ = std::make_unique<Server>();
  Server& s = *server_;
  s.sink = &sink;
  s.options = options_;
  s.set_trouble = [this](std::string text) {
    MutexLock lock(mu_);
    trouble_ = std::move(text);
  };
  s.set_trouble("");
  s.set_trackers = [this](std::vector<Tracker> trackers) {
    MutexLock lock(mu_);
    trackers_ = std::move(trackers);
  };
  s.set_trackers({});
  s.next_ping_id = std::random_device{}();
  boost::system::error_code ec;
  const asio::ip::address address = asio::ip::make_address(options_.address, ec);
  if (ec)
    return Status::InvalidArgument("slimevr: '" + options_.address + "' is not an IP address");
  const udp::endpoint at(address, options_.port);
  s.socket.open(at.protocol(), ec);
  if (!ec) s.socket.set_option(asio::socket_base::broadcast(true), ec);
  if (!ec) s.socket.bind(at, ec);
  if (ec) {
    server_.reset();
    return Status::Io("slimevr: cannot listen on UDP " + options_.address + ":" +
                      std::to_string(options_.port) + ": " + ec.message());
  }
  bound_port_ = s.socket.local_endpoint().port();
  s.Receive();
  s.Tick();
  s.PingTick();
  thread_ = std::thread([&s] { s.io.run(); });
  return Status::Ok();
}

std::vector<SlimeVrSource::Tracker> SlimeVrSource::trackers() const {
  MutexLock lock(mu_);
  return trackers_;
}

std::string SlimeVrSource::Trouble() const {
  MutexLock lock(mu_);
  return trouble_;
}

void SlimeVrSource::Stop() {
  if (server_) server_->io.stop();
  if (thread_.joinable()) thread_.join();
  server_.reset();
}

}  // namespace emotion::agent
