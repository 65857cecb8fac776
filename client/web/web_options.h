// emotion-web's options as one struct, nested by part (docs/portal.md, "Running it"): its flags
// declared once (ops/flags.h) and the whole checked once by SanitizeOptions, after which main()
// only reads it.
#pragma once

#include <string>

#include "emotion/client/connection.h"
#include "emotion/programme.h"
#include "emotion/status.h"
#include "emotion/v1/channel.h"
#include "http.h"
#include "ops/flags.h"

namespace emotion::web {

struct WebOptions {
  WebOptions() { server.server = client::kDefaultServer; }
  v1::ChannelOptions server;                // the session server; ca_pem from ca_file
  std::string ca_file;                      // its CA (PEM): talk to it over TLS
  HttpOptions http;                         // listen; the TLS PEMs from the files below
  std::string tls_cert_file, tls_key_file;  // serve HTTPS: both or neither
  bool allow_remote = false;                // without TLS, listen on a non-loopback address anyway
  std::string port_file;                    // the bound port is written there
  std::string metrics_listen;     // HOST:PORT of /metrics (ops::ListenAddress); empty: none
  double live_rate_hz = 50;       // PortalOptions::live_rate_hz
  AttentionThresholds attention;  // PortalOptions::attention
};

// Every flag of emotion-web, into `options`.
void DeclareFlags(ops::Flags& flags, WebOptions& options);

// Checks what no single flag can (the TLS pair, a non-loopback address without TLS) and reads
// the files the options name (the certificate, its key, the server's CA), so what runs next reads
// nothing from disk. INVALID_ARGUMENT says which flag or file.
Status SanitizeOptions(WebOptions& options);

}  // namespace emotion::web
