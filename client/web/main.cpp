// emotion-web: the therapist's portal (docs/portal.md). Serves HTTP (or HTTPS) and speaks gRPC to
// emotion-server with each signed-in user's own token. Runs until SIGTERM or SIGINT.
#include <signal.h>

#include <boost/asio/ip/address.hpp>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "emotion/client/connection.h"
#include "emotion/v1/listen_address.h"
#include "http.h"
#include "ops/log.h"
#include "ops/metrics.h"
#include "portal.h"
#include "web_metrics.h"

namespace {

constexpr const char* kUsage = R"(usage: emotion-web [options]

  --server HOST:PORT         the session server (default 127.0.0.1:50051)
  --ca FILE                  the server's CA certificate (PEM): talk to it over TLS
  --listen HOST:PORT         where browsers connect (default 127.0.0.1:8080; port 0: any free port)
  --tls-cert FILE --tls-key FILE   serve HTTPS (PEM); cookies are then Secure
  --allow-remote             listen on a non-loopback address without TLS
  --port-file FILE           write the bound port there once the portal accepts connections
  --metrics-listen [HOST:]PORT   serve /metrics for Prometheus there (a bare port: 127.0.0.1;
                             no authentication: keep it on loopback or a private network)
  --live-rate-hz N           frame events a second in the live view (default 50, 10..120)
  --trusted-proxy ADDRESS    a reverse proxy in front (repeatable): for its requests the client
                             is the last address of X-Forwarded-For (the sign-in limits per client)
)";

int Usage(const std::string& what) {
  std::cerr << "emotion-web: " << what << "\n" << kUsage;
  return 2;
}

bool ReadSmallFile(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  out = s.str();
  return out.size() <= (1u << 20);
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = emotion::client::kDefaultServer, ca_file, cert_file, key_file, port_file,
              metrics_listen;
  emotion::web::HttpOptions http;
  bool allow_remote = false;
  float live_rate = 50;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--server") {
      if (!value(&server)) return Usage("--server needs HOST:PORT");
    } else if (a == "--ca") {
      if (!value(&ca_file)) return Usage("--ca needs a file");
    } else if (a == "--listen") {
      if (!value(&http.listen)) return Usage("--listen needs HOST:PORT");
    } else if (a == "--tls-cert") {
      if (!value(&cert_file)) return Usage("--tls-cert needs a file");
    } else if (a == "--tls-key") {
      if (!value(&key_file)) return Usage("--tls-key needs a file");
    } else if (a == "--metrics-listen") {
      if (!value(&v)) return Usage("--metrics-listen needs [HOST:]PORT");
      auto address = emotion::ops::ListenAddress(v);
      if (!address.ok()) return Usage(address.status().message());
      metrics_listen = *address;
    } else if (a == "--port-file") {
      if (!value(&port_file)) return Usage("--port-file needs a file");
    } else if (a == "--allow-remote") {
      allow_remote = true;
    } else if (a == "--trusted-proxy") {
      boost::system::error_code ec;
      if (!value(&v)) return Usage("--trusted-proxy needs an address");
      const auto address = boost::asio::ip::make_address(v, ec);
      if (ec) return Usage("--trusted-proxy " + v + ": not an IP address");
      http.trusted_proxies.insert(address.to_string());
    } else if (a == "--live-rate-hz") {
      char* end = nullptr;
      if (!value(&v)) return Usage("--live-rate-hz needs a number");
      live_rate = std::strtof(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(live_rate >= 10 && live_rate <= 120)) {
        return Usage("--live-rate-hz needs a number from 10 to 120");
      }
    } else {
      return Usage("unknown option '" + a + "'");
    }
  }
  if (cert_file.empty() != key_file.empty()) return Usage("--tls-cert and --tls-key go together");
  if (!cert_file.empty()) {
    if (!ReadSmallFile(cert_file, http.tls_cert_pem))
      return Usage("cannot read the certificate " + cert_file);
    if (!ReadSmallFile(key_file, http.tls_key_pem)) return Usage("cannot read the key " + key_file);
  }
  if (cert_file.empty() && !allow_remote && !emotion::v1::ListensOnLoopbackOnly(http.listen)) {
    return Usage("--listen " + http.listen +
                 " is not a loopback address: serve TLS (--tls-cert, --tls-key) "
                 "or say --allow-remote");
  }

  // Signals are taken by sigwait() below; every thread started from here on (gRPC's among them)
  // inherits the mask, so SIGTERM reaches the orderly stop instead of ending the process.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  emotion::v1::ChannelOptions channel;
  channel.server = server;
  if (!ca_file.empty()) {
    auto ca = emotion::v1::ReadCaFile(ca_file);
    if (!ca.ok()) return Usage(ca.status().message());
    channel.ca_pem = *ca;
  }
  emotion::web::PortalOptions portal_options;
  portal_options.channel = emotion::v1::OpenChannel(channel);
  portal_options.server = server;
  portal_options.ca_pem = channel.ca_pem;  // for the replica a live session runs on
  portal_options.secure_cookies = !cert_file.empty();
  portal_options.live_rate_hz = live_rate;
  emotion::web::Portal portal(portal_options);
  portal.ConfigureHttp(http);
  emotion::web::WebMetrics metrics;
  if (!metrics_listen.empty()) {  // counted only when someone can read the counts
    http.on_answer = [&metrics](const emotion::web::Request& r, int status) {
      metrics.Answered(r.path, status);
    };
  }

  using emotion::ops::Log;
  using emotion::ops::Severity;
  emotion::ops::SetProgram("emotion-web");
  auto web = emotion::web::HttpServer::Start(
      http, [&portal](const emotion::web::Request& r) { return portal.Handle(r); });
  if (!web.ok()) {
    Log(Severity::kError, "start_failed", web.status().message());
    return 1;
  }
  std::unique_ptr<emotion::ops::Listener> metrics_listener;  // stops first, before the portal
  if (!metrics_listen.empty()) {
    emotion::web::HttpServer* served = web->get();
    auto listener = emotion::ops::Listener::Start(
        metrics_listen, metrics.registry(),
        [&metrics, served] { metrics.SetOpenStreams(served->open_streams()); });
    if (!listener.ok()) {
      Log(Severity::kError, "start_failed", listener.status().message());
      return 1;
    }
    metrics_listener = std::move(*listener);
    const std::string port = std::to_string(metrics_listener->port());
    Log(Severity::kInfo, "metrics_listening", "metrics on port " + port, {{"port", port}});
  }
  const std::string scheme = cert_file.empty() ? "http" : "https";
  const std::string host = http.listen.substr(0, http.listen.rfind(':'));
  const std::string port = std::to_string((*web)->port());
  Log(Severity::kInfo, "listening",
      "the portal is at " + scheme + "://" + host + ":" + port + "/ (session server " + server +
          ")",
      {{"port", port}, {"server", server}});
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    std::ofstream(tmp) << (*web)->port() << "\n";
    std::error_code ec;
    std::filesystem::rename(tmp, port_file, ec);
    if (ec) {
      Log(Severity::kError, "start_failed", "cannot write " + port_file + ": " + ec.message());
      return 1;
    }
  }
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  Log(Severity::kInfo, "stopping", std::string("stopping (") + strsignal(signal_number) + ")");
  (*web)->Stop();
  return 0;
}
