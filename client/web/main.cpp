// emotion-web: the therapist's portal (docs/portal.md). Serves HTTP (or HTTPS) and speaks gRPC to
// emotion-server with each signed-in user's own token. Runs until SIGTERM or SIGINT.
#include <string>

#include "http.h"
#include "ops/log.h"
#include "ops/metrics.h"
#include "ops/program.h"
#include "portal.h"
#include "web_metrics.h"
#include "web_options.h"

int main(int argc, char** argv) {
  emotion::web::WebOptions options;
  emotion::ops::Flags flags("emotion-web", "usage: emotion-web [options]");
  emotion::web::DeclareFlags(flags, options);
  if (const int exit_code = flags.Finish(flags.Parse(argc, argv)); exit_code >= 0) return exit_code;
  if (const emotion::Status s = emotion::web::SanitizeOptions(options); !s.ok())
    return flags.Refuse(s);
  emotion::web::HttpOptions http = options.http;  // the portal adds its own limits below
  const std::string& server = options.server.server;

  const sigset_t stop_signals = emotion::ops::BlockStopSignals();

  emotion::web::PortalOptions portal_options;
  portal_options.channel = emotion::v1::OpenChannel(options.server);
  portal_options.server = server;
  portal_options.ca_pem = options.server.ca_pem;  // for the replica a live session runs on
  portal_options.secure_cookies = !options.tls_cert_file.empty();
  portal_options.live_rate_hz = static_cast<float>(options.live_rate_hz);
  portal_options.attention = options.attention;
  emotion::web::Portal portal(portal_options);
  emotion::web::WebMetrics metrics;
  const std::string& metrics_listen = options.metrics_listen;
  if (!metrics_listen.empty()) {  // counted only when someone can read the counts
    http.on_answer = [&metrics](const emotion::web::Request& r, int status) {
      metrics.Answered(r.path, status);
    };
  }

  using emotion::ops::Log;
  using emotion::ops::Severity;
  emotion::ops::SetProgram("emotion-web");
  auto web = portal.Serve(http);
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
  const std::string scheme = options.tls_cert_file.empty() ? "http" : "https";
  const std::string host = http.listen.substr(0, http.listen.rfind(':'));
  const std::string port = std::to_string((*web)->port());
  Log(Severity::kInfo, "listening",
      "the portal is at " + scheme + "://" + host + ":" + port + "/ (session server " + server +
          ")",
      {{"port", port}, {"server", server}});
  if (!options.port_file.empty()) {
    if (const emotion::Status s = emotion::ops::WritePortFile(options.port_file, (*web)->port());
        !s.ok()) {
      Log(Severity::kError, "start_failed", s.message());
      return 1;
    }
  }
  const std::string signal_name = emotion::ops::WaitForStopSignal(stop_signals);
  Log(Severity::kInfo, "stopping", "stopping (" + signal_name + ")");
  (*web)->Stop();
  return 0;
}
