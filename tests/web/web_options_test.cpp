// emotion-web's options (client/web/web_options.h): its real flags into WebOptions, and
// SanitizeOptions on what no single flag can check: the TLS pair and its files, a non-loopback
// address without TLS, the server's CA, the proxies and the metrics address as the portal uses
// them.
#include "web_options.h"

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "temp_dir.h"

namespace emotion::testing {
namespace {

struct Outcome {
  Status parsed, sanitized;
  web::WebOptions options;
};

Outcome Run(const std::vector<std::string>& args) {
  Outcome out;
  ops::Flags flags("emotion-web", "usage: emotion-web [options]");
  web::DeclareFlags(flags, out.options);
  std::vector<const char*> argv{"emotion-web"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  out.parsed = flags.Parse(static_cast<int>(argv.size()), argv.data());
  if (out.parsed.ok()) out.sanitized = web::SanitizeOptions(out.options);
  return out;
}

TEST_CASE("web options: the defaults, and the flags into their parts", "[web]") {
  const Outcome plain = Run({});
  REQUIRE(plain.sanitized.ok());
  CHECK(plain.options.server.server == "127.0.0.1:50051");
  CHECK(plain.options.http.listen == "127.0.0.1:8080");
  CHECK(plain.options.http.tls_cert_pem.empty());
  CHECK(plain.options.live_rate_hz == 50);

  const Outcome o = Run({"--server", "db.clinic:50051", "--listen", "127.0.0.1:0", "--live-rate-hz",
                         "30", "--metrics-listen", "9100", "--trusted-proxy", "10.0.0.1",
                         "--trusted-proxy", "::1", "--port-file", "p"});
  REQUIRE(o.sanitized.ok());
  CHECK(o.options.server.server == "db.clinic:50051");
  CHECK(o.options.live_rate_hz == 30);
  CHECK(o.options.metrics_listen == "127.0.0.1:9100");
  CHECK(o.options.http.trusted_proxies == std::set<std::string>{"10.0.0.1", "::1"});
  CHECK(o.options.port_file == "p");
}

TEST_CASE("web options: what does not hold together is refused, naming the flag", "[web]") {
  CHECK(Run({"--tls-cert", "c.pem"}).sanitized.message() == "--tls-cert and --tls-key go together");
  CHECK(Run({"--listen", "0.0.0.0:8080"}).sanitized.message().find("is not a loopback address") !=
        std::string::npos);
  CHECK(Run({"--listen", "0.0.0.0:8080", "--allow-remote"}).sanitized.ok());
  CHECK(Run({"--tls-cert", "/nonexistent/c.pem", "--tls-key", "/nonexistent/k.pem"})
            .sanitized.message() == "cannot open the --tls-cert file /nonexistent/c.pem");
  CHECK(Run({"--ca", "/nonexistent/ca.pem"}).sanitized.message().find("/nonexistent/ca.pem") !=
        std::string::npos);
  CHECK(Run({"--trusted-proxy", "proxy.local"}).parsed.message() ==
        "--trusted-proxy proxy.local: not an IP address");
  CHECK_FALSE(Run({"--live-rate-hz", "500"}).parsed.ok());
  CHECK_FALSE(Run({"--metrics-listen", "not-a-port"}).parsed.ok());
}

TEST_CASE("web options: TLS files are read once, so the portal may listen anywhere", "[web]") {
  TempDir dir;
  const std::string cert = (dir.path() / "c.pem").string(), key = (dir.path() / "k.pem").string();
  std::ofstream(cert) << "-----BEGIN CERTIFICATE-----\nMII\n-----END CERTIFICATE-----\n";
  std::ofstream(key) << "-----BEGIN PRIVATE KEY-----\nMII\n-----END PRIVATE KEY-----\n";
  const Outcome o = Run({"--tls-cert", cert, "--tls-key", key, "--listen", "0.0.0.0:8443"});
  REQUIRE(o.sanitized.ok());
  CHECK(o.options.http.tls_cert_pem.find("BEGIN CERTIFICATE") != std::string::npos);
  CHECK(o.options.http.tls_key_pem.find("BEGIN PRIVATE KEY") != std::string::npos);
  // A file too big to be a PEM is not read into memory as one.
  std::ofstream(key, std::ios::trunc) << std::string((1 << 20) + 1, 'x');
  CHECK(Run({"--tls-cert", cert, "--tls-key", key}).sanitized.message() ==
        "the --tls-key file " + key + " is larger than 1 MiB");
  // Whatever the path names, no more than that is read: an endless file is refused at once.
  CHECK(Run({"--tls-cert", "/dev/zero", "--tls-key", key}).sanitized.message() ==
        "the --tls-cert file /dev/zero is larger than 1 MiB");
}

}  // namespace
}  // namespace emotion::testing
