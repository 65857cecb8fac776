// The therapist's portal: the pages of emotion-web (docs/portal.md). Every page is made from gRPC
// calls to the session server with the signed-in user's own token, so what a user may see and do
// is decided there; the portal adds the browser's side of security (the cookie, CSRF, the
// Content-Security-Policy, escaping) and turns the server's answers into pages.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <string>

#include "emotion/programme.h"
#include "http.h"

namespace emotion::web {

struct PortalOptions {
  std::shared_ptr<grpc::Channel> channel;  // to emotion-server
  std::string server;                      // its address, for messages
  // The roots `channel` checks the server with (empty: plaintext): the live view's stream goes
  // to the replica that runs the session (emotion/client/replica.h) over a channel of its own.
  std::string ca_pem;
  bool secure_cookies = false;  // served over TLS: cookies are Secure
  // The live view's rate: frame events a second asked of the server's Watch stream.
  float live_rate_hz = 50;
  // Pages that hold a whole take in memory while they are made (a session's report, the routine
  // editor and its timeline; an hour's take is about 240 MB then, its bytes and its frames): at
  // most this many at once. One more waits up to 10 s for its turn, then gets 503.
  int max_take_pages = 2;
  // When the patients' list puts a patient first (docs/programme.md, "Who needs attention").
  AttentionThresholds attention;
};

// The routine upload's largest body: a routine file and its expert take as multipart form data,
// within the server's own limits (1 MiB and 8 MiB, docs/server.md).
inline constexpr std::size_t kMaxUploadBytes = 10 << 20;
inline constexpr const char* kUploadPath = "/admin/routines";
// The pages whose POST has the session server check a password (Argon2id: the slow lane).
inline constexpr const char* kPasswordPaths[] = {"/login", "/password", "/admin/accounts"};

// The page a path is, as the portal's metrics name it: the route with its numbers as {id}
// ("/sessions/{id}/routine"), "/static/*" for the style sheet and scripts, "other" for any path
// that is no page. A bounded set, whatever the path.
std::string PageOfPath(const std::string& path);

class Portal {
 public:
  explicit Portal(PortalOptions options);
  ~Portal();
  Portal(const Portal&) = delete;
  Portal& operator=(const Portal&) = delete;

  // Thread-safe: the HTTP server calls it from several threads at once.
  Response Handle(const Request& request);
  // The most pages that held a whole take at once since the portal started (what
  // PortalOptions::max_take_pages bounds).
  int take_pages_peak() const;

  // What the portal asks of its HTTP server (docs/portal.md, "Limits"): the routine upload's
  // large body, only for a signed-in administrator as the session server knows them, asked
  // before the body is read; and the sign-in lane for the pages that have a password checked
  // (signing in, changing one's password, creating an account). `http` must not outlive this.
  void ConfigureHttp(HttpOptions& http) const;
  // An HTTP server on `http` (ConfigureHttp applied) whose every request is Handle's. The server
  // must not outlive this portal.
  Result<std::unique_ptr<HttpServer>> Serve(HttpOptions http);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The cookie that holds the token, the sign-in form's nonce cookie, and the form field / header
// with the CSRF token. Served over TLS the cookies' names carry the `__Host-` prefix (CookieName).
inline constexpr const char* kTokenCookie = "emotion_token";
inline constexpr const char* kLoginCookie = "emotion_login";
inline constexpr const char* kCsrfField = "csrf";
// A cookie's name as the portal sets and reads it: with TLS `__Host-` + `base`, a name browsers
// accept only from this host itself, Secure and for Path=/, so a sibling subdomain cannot set it
// for the user; over plain HTTP (loopback only) `base`.
std::string CookieName(const char* base, bool secure);

// The CSRF token of a signed-in user: a TokenKey (emotion/client/token_keys.h) of their session
// token, so it needs no state and changes with every sign-in.
std::string CsrfTokenFor(const std::string& secret);

}  // namespace emotion::web
