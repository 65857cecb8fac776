// The web portal's HTTP/1.1 server (Boost.Beast), kept at the edge: handlers see a parsed Request
// and return a Response, never a Beast type. One thread does all socket I/O; handlers run on a
// small pool, because each one makes blocking gRPC calls; a streamed body (a take download, the
// live view's event stream) is produced on a thread of its own and written as HTTP chunks.
//
// Everything from the network is bounded (docs/portal.md, "Limits"): the request line and headers,
// the body (larger only where a path asks for it, the routine upload), the number of connections
// and of streams, and how long a connection may take to send a request.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "emotion/status.h"

namespace emotion::web {

struct Request {
  std::string method;                        // "GET", "POST", ...
  std::string path;                          // decoded, without the query: "/patients/7"
  std::map<std::string, std::string> query;  // decoded
  std::map<std::string, std::string> form;   // an application/x-www-form-urlencoded body
  std::map<std::string, std::string> cookies;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;                            // as sent
  bool secure = false;                         // arrived over TLS
  // Who sent it: the peer's address, or, from a trusted proxy (HttpOptions::trusted_proxies),
  // the last address of its X-Forwarded-For.
  std::string client;

  // "" when absent.
  const std::string& Header(const std::string& lower_name) const;
  const std::string& Query(const std::string& name) const;
  const std::string& Form(const std::string& name) const;
  const std::string& Cookie(const std::string& name) const;
};

// Where a streamed body goes. Write blocks while the client is slower than the producer (at most
// 256 KiB wait in memory) and returns false once the client is gone; the producer then stops.
class BodySink {
 public:
  virtual ~BodySink() = default;
  virtual bool Write(std::string_view bytes) = 0;
  // `cancel` runs once when the client goes away or the server stops (at once if that happened
  // already), from another thread: a producer blocked elsewhere (a gRPC read) uses it to give up.
  // It may run after the producer has returned, so it must own what it touches (a shared_ptr).
  virtual void OnClose(std::function<void()> cancel) = 0;
};

struct Response {
  int status = 200;
  std::string content_type = "text/html; charset=utf-8";
  std::vector<std::pair<std::string, std::string>> headers;  // Location, Set-Cookie, ...
  std::string body;
  // When set, the body is streamed instead: `stream` runs on a thread of its own and writes it.
  // If it throws, the body ends without HTTP's last chunk, so the client knows it is cut short.
  std::function<void(BodySink&)> stream;
  // For an event stream: written when nothing else was for keepalive_every, so a client that went
  // away is noticed while the producer waits. Empty for a download, where it would corrupt the
  // file.
  std::string keepalive;

  Response& Header(std::string name, std::string value) {
    headers.emplace_back(std::move(name), std::move(value));
    return *this;
  }
};

using Handler = std::function<Response(const Request&)>;

struct HttpOptions {
  std::string listen = "127.0.0.1:8080";  // HOST:PORT; port 0: any free one
  std::string tls_cert_pem, tls_key_pem;  // both empty: plain HTTP
  std::size_t max_connections = 256;
  std::size_t max_streams = 32;
  std::size_t max_header_bytes = 16 << 10;
  std::size_t max_body_bytes = 1 << 20;
  // Paths (exact) that may send a bigger body, and how big: the routine upload. Only when
  // may_send_large_body (given the request's Cookie header; it runs on a handler thread and may
  // ask the session server) says yes, and only this many at once, from the check until the
  // answer is written; otherwise the path has max_body_bytes like any other.
  std::map<std::string, std::size_t> large_bodies;
  std::function<bool(const std::string& cookie_header)> may_send_large_body;
  std::size_t max_large_bodies_at_once = 4;
  // Requests that are slow by design (a sign-in: the server checks the password with Argon2id)
  // run in a lane of their own, so that a flood of them leaves every other page answering: POSTs
  // to `paths` run on `threads` threads of their own, with at most `max_waiting` more in line,
  // and at most `per_client` running or in line for one client (Request::client). A free thread
  // goes to the waiter whose client has the fewest running, then to the one that came first, so
  // one address flooding cannot starve another. Past the limits requests are answered at once:
  // 429 for the client's own, 503 for the lane's.
  struct SlowLane {
    std::set<std::string> paths;
    int threads = 4;
    std::size_t max_waiting = 32;
    std::size_t per_client = 8;
  } slow_lane;
  // Addresses of reverse proxies in front of the portal: for requests from them, the client is
  // the last address of X-Forwarded-For (what the proxy saw). From anyone else the header is
  // ignored.
  std::set<std::string> trusted_proxies;
  std::chrono::milliseconds request_timeout{30000};  // to send one whole request
  std::chrono::milliseconds idle_timeout{60000};     // between requests on a kept-alive connection
  std::chrono::milliseconds write_timeout{30000};    // for one write to a client to drain
  std::chrono::milliseconds keepalive_every{15000};
  int handler_threads = 4;
  // Exact paths answered on the I/O thread itself, GET and HEAD only, never waiting for a handler
  // thread: what must answer while every handler is busy (the health check an orchestrator
  // restarts the portal by). Each must be quick and never block.
  std::map<std::string, std::function<Response()>> on_io_thread;
  // Called on the I/O thread with every request answered and its status, before the answer is
  // written: for counting (WebMetrics), so it must be quick. A request refused before any
  // handler saw it (malformed, too large, badly framed) comes with no path.
  std::function<void(const Request& request, int status)> on_answer;
};

class HttpServer {
 public:
  // Binds and starts serving. Errors say which address or certificate was wrong.
  static Result<std::unique_ptr<HttpServer>> Start(const HttpOptions& options, Handler handler);
  ~HttpServer();  // Stop()
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const;
  // Streamed answers (event streams, downloads) being written now.
  std::size_t open_streams() const;
  // Stops accepting, ends every connection and stream, and waits for the handlers to return.
  void Stop();

  struct Impl;

 private:
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// %XX and '+' decoding of a query or form value; false for a malformed escape.
bool UrlDecode(std::string_view in, std::string& out);
// Whether `text` is well-formed UTF-8 (no overlong forms, surrogates or code points past
// U+10FFFF): what the server's proto3 strings take. Requests whose address, query or form is not
// are refused with 400 naming the field.
bool IsUtf8(std::string_view text);
// Percent-encodes everything but unreserved characters, for a URL or form value.
std::string UrlEncode(std::string_view in);
// The most fields of a query, and of a form (the routine editor's sends a dozen a milestone, for
// up to 64 milestones; the body's own limit bounds the bytes).
inline constexpr std::size_t kMaxQueryFields = 64;
inline constexpr std::size_t kMaxFormFields = 1024;
// `a=1&b=2` into a map; false when malformed or over max_fields fields.
bool ParseUrlEncoded(std::string_view text, std::map<std::string, std::string>& out,
                     std::size_t max_fields = kMaxQueryFields);
// A `Cookie:` header into a map. A name sent more than once is left out: which of the values
// is whose cannot be told.
std::map<std::string, std::string> ParseCookies(std::string_view header);

}  // namespace emotion::web
