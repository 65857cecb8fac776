// Capture agent latency: from a sensor packet's arrival to its frame on the gRPC stream.
//
// A load generator, not a Google Benchmark: the target is a distribution (median < 1 ms, p99 <
// 5 ms). It runs the real agent (source, pose assembler, spool file with a flush per frame,
// uploader) against an in-process Sessions server that notes when each frame arrives, and a fake
// sensor that notes when it sent each packet: an Xbus Master with ten MTx on a pseudo-terminal,
// or a SlimeVR tracker with ten sensors sending one bundle per frame over loopback UDP. The
// figure is receive time minus send time, so it also counts the pty or UDP hop and the gRPC
// transfer: an upper bound on the agent's own part.
//
// The Xbus Master starts at 115200 baud, where ten MTx at 100 Hz do not fit: the agent raises it
// with SetBaudrate before streaming, and the master sends every BusData at the negotiated rate
// (the fake checks the agent's end of the pty is set to it). A pseudo-terminal carries bytes at
// the same speed whatever the rate, so the figure does not include the 2 ms a BusData of ten MTx
// takes on a real 921600 baud line (8 ms at 230400).
//
//   agent_latency_bench [--source xsens|slimevr] [--frames N] [--rate HZ] [--batch-ms B] [--local
//   0|1]
// (--batch-ms: the uploader's batch interval, emotion-agent --batch-ms; 0, the default, one frame
//  a message as before batches: the server here then does not offer them)
//
// In the same run a reader of the agent's local pose stream (docs/capture-agent.md, "Local pose
// stream") at rate 0 notes when each frame reaches it: the latency of the avatar the client beside
// the agent draws, which no batch interval or server round trip adds to. --local 0: no local
// stream served or read, as before it.
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture-agent/agent.h"
#include "capture-agent/sources/slimevr/slimevr_source.h"
#include "capture-agent/sources/xsens/xsens_source.h"
#include "emotion/client/local_pose.h"
#include "emotion/v1/agent.grpc.pb.h"
#include "emotion/v1/sessions.grpc.pb.h"
#include "fake_xbus_device.h"
#include "temp_dir.h"

namespace {

using namespace emotion;
using namespace emotion::agent;
namespace v1 = emotion::v1;
using Clock = std::chrono::steady_clock;

// Just enough of the Sessions service: one session, an ingest stream that notes arrival times
// and acknowledges every frame at once.
class TimingSessions final : public v1::Sessions::Service {
 public:
  explicit TimingSessions(bool batches) : batches_(batches) {}
  grpc::Status GetCurrentSession(grpc::ServerContext*, const v1::GetCurrentSessionRequest*,
                                 v1::Session* out) override {
    out->set_id(1);
    out->set_state(v1::SESSION_STATE_ACTIVE);
    return grpc::Status::OK;
  }
  grpc::Status Ingest(
      grpc::ServerContext*,
      grpc::ServerReaderWriter<v1::IngestReply, v1::IngestMessage>* stream) override {
    v1::IngestMessage m;
    if (!stream->Read(&m) || !m.has_hello())
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "hello first");
    v1::IngestReply ready;
    ready.mutable_ready()->set_durable_sequence(0);
    ready.mutable_ready()->set_accepts_batches(batches_);
    stream->Write(ready);
    while (stream->Read(&m)) {
      if (!m.has_frame() && !m.has_frames()) continue;
      const auto now = Clock::now();
      std::uint64_t last = 0;
      {
        std::lock_guard lock(mu_);
        if (m.has_frame()) {
          last = m.frame().sequence();
          received_[last] = now;
        }
        for (const v1::PoseFrame& f : m.frames().frames()) {
          last = f.sequence();
          received_[last] = now;
        }
      }
      cv_.notify_all();
      v1::IngestReply ack;
      ack.mutable_ack()->set_durable_sequence(last);
      stream->Write(ack);
    }
    return grpc::Status::OK;
  }
  bool WaitFor(std::uint64_t sequence, std::chrono::seconds timeout) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return received_.count(sequence) > 0; });
  }
  Clock::time_point At(std::uint64_t sequence) {
    std::lock_guard lock(mu_);
    return received_.at(sequence);
  }

 private:
  const bool batches_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::uint64_t, Clock::time_point> received_;
};

std::vector<std::uint8_t> Be32(std::uint32_t v) {
  return {static_cast<std::uint8_t>(v >> 24), static_cast<std::uint8_t>(v >> 16),
          static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v)};
}
void Put(std::vector<std::uint8_t>& out, const std::vector<std::uint8_t>& b) {
  out.insert(out.end(), b.begin(), b.end());
}
void PutF(std::vector<std::uint8_t>& out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  Put(out, Be32(u));
}

// A SlimeVR board with ten sensors on loopback, sending one bundle of ten rotations per frame.
class BundleTracker {
 public:
  explicit BundleTracker(std::uint16_t port) {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    to_.sin_family = AF_INET;
    to_.sin_port = htons(port);
    to_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~BundleTracker() { close(fd_); }
  void Handshake() {
    std::vector<std::uint8_t> p = Be32(3);
    Put(p, Be32(0));
    Put(p, Be32(0));
    for (int v : {4, 5, 2, 0, 0, 0, 22}) Put(p, Be32(static_cast<std::uint32_t>(v)));
    p.push_back(0);
    p.insert(p.end(), {2, 0, 0, 0, 0, 1});
    Send(p);
    std::uint8_t reply[128];
    (void)recv(fd_, reply, sizeof reply, 0);  // the 64-byte handshake reply
  }
  void SendFrame(std::uint64_t number, double yaw_deg) {
    std::vector<std::uint8_t> p = Be32(100);
    Put(p, Be32(static_cast<std::uint32_t>(number >> 32)));
    Put(p, Be32(static_cast<std::uint32_t>(number)));
    for (std::uint8_t sensor = 0; sensor < 10; ++sensor) {
      std::vector<std::uint8_t> inner = Be32(17);
      inner.push_back(sensor);
      inner.push_back(1);
      const double h = (yaw_deg + sensor) * kRadPerDeg / 2;
      for (double c : {0.0, 0.0, std::sin(h), std::cos(h)}) PutF(inner, static_cast<float>(c));
      inner.push_back(3);
      p.push_back(0);
      p.push_back(static_cast<std::uint8_t>(inner.size()));
      Put(p, inner);
    }
    Send(p);
  }

 private:
  void Send(const std::vector<std::uint8_t>& p) {
    sendto(fd_, p.data(), p.size(), 0, reinterpret_cast<const sockaddr*>(&to_), sizeof to_);
  }
  int fd_;
  sockaddr_in to_{};
};

// The client beside the agent: reads the local pose stream, every frame, noting arrivals.
class LocalReader {
 public:
  explicit LocalReader(int port)
      : stub_(v1::CaptureAgent::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                            grpc::InsecureChannelCredentials()))),
        thread_([this] { Run(); }) {}
  ~LocalReader() {
    context_.TryCancel();
    thread_.join();
  }
  std::map<std::uint64_t, Clock::time_point> arrivals() {
    std::lock_guard lock(mu_);
    return received_;
  }

 private:
  void Run() {
    // The challenge as the rendering client answers it (emotion/client/local_pose.h).
    v1::PoseChallenge challenge;
    {
      grpc::ClientContext ask;
      if (!stub_->Challenge(&ask, v1::PoseChallengeRequest(), &challenge).ok()) return;
    }
    const std::string client_nonce = client::NewLocalPoseNonce();
    context_.AddMetadata("authorization",
                         "Bearer " + client::LocalPoseProof("bench", client::LocalPoseKey::kClient,
                                                            challenge.agent_nonce(), client_nonce));
    v1::PoseWatchRequest req;
    req.set_max_rate_hz(0);
    req.set_agent_nonce(challenge.agent_nonce());
    req.set_client_nonce(client_nonce);
    auto reader = stub_->WatchPose(&context_, req);
    v1::PoseUpdate u;
    while (reader->Read(&u)) {
      const auto now = Clock::now();
      std::lock_guard lock(mu_);
      received_[u.frame().sequence()] = now;
    }
    (void)reader->Finish();
  }
  std::unique_ptr<v1::CaptureAgent::Stub> stub_;
  grpc::ClientContext context_;
  std::mutex mu_;
  std::map<std::uint64_t, Clock::time_point> received_;
  std::thread thread_;
};

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t i =
      std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p / 100.0 * v.size())) - 1);
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  std::string source_kind = "xsens";
  int frames = 1000;
  double rate = 100;
  int batch_ms = 0;
  bool local_stream = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--source")
      source_kind = argv[i + 1];
    else if (a == "--frames")
      frames = std::max(100, std::atoi(argv[i + 1]));
    else if (a == "--rate")
      rate = std::max(1.0, std::atof(argv[i + 1]));
    else if (a == "--batch-ms")
      batch_ms = std::clamp(std::atoi(argv[i + 1]), 0, 1000);
    else if (a == "--local")
      local_stream = std::atoi(argv[i + 1]) != 0;
  }
  const int warmup = 50;

  TimingSessions service(batch_ms > 0);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();

  emotion::testing::TempDir dir;
  std::unique_ptr<emotion::agent::testing::FakeXbusDevice> xbus;
  std::unique_ptr<Source> source;
  SlimeVrSource* slimevr = nullptr;
  XsensSource* xsens = nullptr;
  if (source_kind == "xsens") {
    std::vector<std::uint32_t> ids;
    for (std::uint32_t i = 0; i < 10; ++i) ids.push_back(0x00500100 + i);
    xbus = std::make_unique<emotion::agent::testing::FakeXbusDevice>(
        emotion::agent::testing::FakeXbusDevice::Kind::kXbusMaster, ids);
    XsensOptions o;
    o.path = xbus->path();
    auto s = std::make_unique<XsensSource>(o);
    xsens = s.get();
    source = std::move(s);
  } else if (source_kind == "slimevr") {
    SlimeVrOptions o;
    o.address = "127.0.0.1";
    o.port = 0;
    auto s = std::make_unique<SlimeVrSource>(o);
    slimevr = s.get();
    source = std::move(s);
  } else {
    std::fprintf(stderr, "--source must be xsens or slimevr\n");
    return 2;
  }

  AgentOptions options;
  options.spool_path = dir.file("spool.take");
  UploaderOptions up;
  up.server = "127.0.0.1:" + std::to_string(port);
  up.token = "bench";
  up.agent_id = "bench";
  up.batch_interval = std::chrono::milliseconds(batch_ms);
  options.upload = up;
  LocalPoseOptions local;
  local.listen = "127.0.0.1:0";
  local.token = []() -> std::optional<std::string> { return "bench"; };
  if (local_stream) options.local_pose = local;
  auto agent = Agent::Create(std::move(options), std::move(source), SensorMap{});
  if (!agent.ok()) {
    std::fprintf(stderr, "%s\n", agent.status().message().c_str());
    return 1;
  }
  if (Status s = (*agent)->Start(); !s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  std::optional<LocalReader> local_reader;
  if (local_stream) local_reader.emplace((*agent)->local_pose_port());
  std::string link;
  if (xsens) link = xsens->device_summary();
  std::unique_ptr<BundleTracker> tracker;
  if (slimevr) {
    tracker = std::make_unique<BundleTracker>(slimevr->bound_port());
    tracker->Handshake();
  }

  // One packet per frame at `rate`; frame k (from 1) is sequence k.
  std::vector<Clock::time_point> sent(static_cast<std::size_t>(frames) + 1);
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  auto next = Clock::now();
  for (int k = 1; k <= frames; ++k) {
    std::this_thread::sleep_until(next);  // pacing the generator, not waiting for a result
    next += period;
    sent[static_cast<std::size_t>(k)] = Clock::now();
    if (xbus) {
      std::vector<std::array<float, 4>> q;
      for (int i = 0; i < 10; ++i) {
        const double h = (k + i) * 0.1 * kRadPerDeg / 2;
        q.push_back({static_cast<float>(std::cos(h)), 0.f, 0.f, static_cast<float>(std::sin(h))});
      }
      xbus->SendSample(q);  // at the device's rate: the negotiated one
    } else {
      tracker->SendFrame(static_cast<std::uint64_t>(k), k * 0.1);
    }
  }
  if (!service.WaitFor(static_cast<std::uint64_t>(frames), std::chrono::seconds(10))) {
    std::fprintf(stderr, "not every frame reached the server\n");
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the last local frames
  const std::map<std::uint64_t, Clock::time_point> local_arrivals =
      local_reader ? local_reader->arrivals() : std::map<std::uint64_t, Clock::time_point>{};
  (*agent)->Stop();
  server->Shutdown();

  std::vector<double> us;
  for (int k = warmup + 1; k <= frames; ++k) {
    us.push_back(std::chrono::duration<double, std::micro>(
                     service.At(static_cast<std::uint64_t>(k)) - sent[static_cast<std::size_t>(k)])
                     .count());
  }
  std::printf("capture agent latency, %s source, %zu frames at %.0f Hz (after %d warm-up):\n",
              source_kind.c_str(), us.size(), rate, warmup);
  if (xbus) {
    std::printf("  %s; the device sent at %u baud, the agent's end set to %u%s\n", link.c_str(),
                xbus->baud(), xbus->agent_baud(), xbus->overflowed() ? "; THE BUS OVERFLOWED" : "");
    if (xbus->overflowed() || xbus->agent_baud() != xbus->baud()) return 1;
  }
  std::printf("  median %.0f us  p90 %.0f us  p99 %.0f us  max %.0f us\n", Percentile(us, 50),
              Percentile(us, 90), Percentile(us, 99), Percentile(us, 100));
  std::vector<double> local_us;
  for (int k = warmup + 1; k <= frames; ++k) {
    const auto it = local_arrivals.find(static_cast<std::uint64_t>(k));
    if (it == local_arrivals.end()) continue;  // a newer frame had come first
    local_us.push_back(
        std::chrono::duration<double, std::micro>(it->second - sent[static_cast<std::size_t>(k)])
            .count());
  }
  if (!local_us.empty()) {
    std::printf(
        "  local pose stream (%zu of those frames): median %.0f us  p90 %.0f us  p99 %.0f us  max "
        "%.0f us\n",
        local_us.size(), Percentile(local_us, 50), Percentile(local_us, 90),
        Percentile(local_us, 99), Percentile(local_us, 100));
  } else if (local_stream) {
    std::printf("  local pose stream: no frame arrived\n");
  }
  const bool ok = Percentile(us, 50) < 1000 && Percentile(us, 99) < 5000;
  std::printf("  target median < 1000 us, p99 < 5000 us: %s\n", ok ? "met" : "NOT met");
  return ok ? 0 : 1;
}
