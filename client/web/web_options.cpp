#include "web_options.h"

#include <boost/asio/ip/address.hpp>

#include "emotion/v1/listen_address.h"
#include "ops/metrics.h"

namespace emotion::web {

void DeclareFlags(ops::Flags& flags, WebOptions& options) {
  flags
      .Text("--server", &options.server.server, "HOST:PORT",
            "the session server (default 127.0.0.1:50051)")
      .Text("--ca", &options.ca_file, "FILE",
            "the server's CA certificate (PEM): talk to it over TLS")
      .Text("--listen", &options.http.listen, "HOST:PORT",
            "where browsers connect (default 127.0.0.1:8080; port 0: any free port)")
      .Text("--tls-cert", &options.tls_cert_file, "FILE",
            "serve HTTPS (PEM), with --tls-key; cookies are then Secure")
      .Text("--tls-key", &options.tls_key_file, "FILE", "the key of --tls-cert (PEM)")
      .Switch("--allow-remote", &options.allow_remote,
              "listen on a non-loopback address without TLS")
      .Text("--port-file", &options.port_file, "FILE",
            "write the bound port there once the portal accepts connections")
      .Value(
          "--metrics-listen",
          [&options](const std::string& v) {
            auto address = ops::ListenAddress(v);
            if (!address.ok()) return address.status();
            options.metrics_listen = *address;
            return Status::Ok();
          },
          "[HOST:]PORT",
          "serve /metrics for Prometheus there (a bare port: 127.0.0.1; no authentication: keep "
          "it on loopback or a private network)")
      .Number("--live-rate-hz", &options.live_rate_hz, 10, 120, "N",
              "frame events a second in the live view (default 50, 10 to 120)")
      // When a patient needs attention (docs/programme.md, "Who needs attention").
      .Number("--attention-adherence", &options.attention.four_weeks_below_percent, 0, 100, "PCT",
              "attention when adherence over four weeks is under this (default 75)")
      .Number("--attention-week-adherence", &options.attention.week_below_percent, 0, 100, "PCT",
              "attention when adherence this week so far is under this (default 50)")
      .Number("--attention-score-drop", &options.attention.score_drop, 0, 100, "POINTS",
              "attention when the last three scores are this far under the three before "
              "(default 10)")
      .Number("--attention-pain-rise", &options.attention.pain_rise, 0, 10, "POINTS",
              "attention when the last three pain ratings are this far over the three before "
              "(default 2)")
      .Integer("--attention-pain", &options.attention.pain_at_least, 0, 10, "N",
               "attention when the last pain rating is at least this (default 7)")
      .Number("--attention-skipped", &options.attention.skipped_share, 0, 1, "SHARE",
              "attention when more than this share of the last five sessions' poses were let "
              "go at the gate (default 0.25)")
      .Value(
          "--trusted-proxy",
          [&options](const std::string& v) {
            boost::system::error_code ec;
            const auto address = boost::asio::ip::make_address(v, ec);
            if (ec) return Status::InvalidArgument("--trusted-proxy " + v + ": not an IP address");
            options.http.trusted_proxies.insert(address.to_string());
            return Status::Ok();
          },
          "ADDRESS",
          "a reverse proxy in front (repeatable): for its requests the client is the last "
          "address of X-Forwarded-For (the sign-in limits per client)",
          true);
}

Status SanitizeOptions(WebOptions& options) {
  if (options.tls_cert_file.empty() != options.tls_key_file.empty())
    return Status::InvalidArgument("--tls-cert and --tls-key go together");
  if (!options.tls_cert_file.empty()) {
    auto cert = v1::ReadPemFile(options.tls_cert_file, "--tls-cert file");
    if (!cert.ok()) return cert.status();
    auto key = v1::ReadPemFile(options.tls_key_file, "--tls-key file");
    if (!key.ok()) return key.status();
    options.http.tls_cert_pem = std::move(*cert);
    options.http.tls_key_pem = std::move(*key);
  }
  if (options.tls_cert_file.empty() && !options.allow_remote &&
      !v1::ListensOnLoopbackOnly(options.http.listen)) {
    return Status::InvalidArgument("--listen " + options.http.listen +
                                   " is not a loopback address: serve TLS (--tls-cert, "
                                   "--tls-key) or say --allow-remote");
  }
  if (!options.ca_file.empty()) {
    auto ca = v1::ReadCaFile(options.ca_file);
    if (!ca.ok()) return ca.status();
    options.server.ca_pem = std::move(*ca);
  }
  return Status::Ok();
}

}  // namespace emotion::web
