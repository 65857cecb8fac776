#include "http.h"

#include <algorithm>
#include <atomic>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <cctype>
#include <cstdio>
#include <deque>
#include <set>
#include <thread>
#include <utility>
#include <variant>

#include "emotion/mutex.h"
#include "ops/log.h"

namespace emotion::web {
namespace {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;
using boost::system::error_code;

constexpr std::size_t kMaxQueuedStreamBytes = 256 << 10;
constexpr std::size_t kMaxFields = 64;

const std::string kEmpty;

const std::string& Find(const std::map<std::string, std::string>& m, const std::string& key) {
  auto it = m.find(key);
  return it == m.end() ? kEmpty : it->second;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool Decode(std::string_view in, std::string& out, bool plus_is_space) {
  out.clear();
  out.reserve(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    const char c = in[i];
    if (c == '%') {
      if (i + 2 >= in.size()) return false;
      const int hi = HexDigit(in[i + 1]), lo = HexDigit(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return true;
}

// Between a streamed body's producer (its own thread) and the connection writing it (the I/O
// thread). The I/O side waits on `wake_`; the producer cancels that wait by posting to the I/O
// thread, so a wake-up that comes while the I/O side is busy writing is seen when it next looks.
class StreamChannel final : public BodySink, public std::enable_shared_from_this<StreamChannel> {
 public:
  explicit StreamChannel(const net::any_io_executor& io) : io_(io), wake_(io) {}

  bool Write(std::string_view bytes) override ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      space_.Wait(lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
        return closed_ || queued_ < kMaxQueuedStreamBytes;
      });
      if (closed_) return false;
      if (bytes.empty()) return true;
      queue_.emplace_back(bytes);
      queued_ += bytes.size();
    }
    Wake();
    return true;
  }

  void OnClose(std::function<void()> cancel) override ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      if (!closed_) {
        on_close_ = std::move(cancel);
        return;
      }
    }
    cancel();
  }

  // The producer is done; `complete` false: it failed part way, and the body must not look whole.
  void Finish(bool complete) ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(mu_);
      finished_ = true;
      complete_ = complete;
    }
    Wake();
  }

  // The I/O side: everything queued so far, whether the producer is done, and whether it ended
  // well.
  std::string TakeQueued(bool& finished, bool& complete) ABSL_LOCKS_EXCLUDED(mu_) {
    std::string out;
    {
      MutexLock lock(mu_);
      for (const std::string& s : queue_) out += s;
      queue_.clear();
      queued_ = 0;
      finished = finished_;
      complete = complete_;
    }
    space_.NotifyAll();
    return out;
  }

  // The client is gone or the server stops: the producer's writes fail from now on.
  void Close() ABSL_LOCKS_EXCLUDED(mu_) {
    std::function<void()> cancel;
    {
      MutexLock lock(mu_);
      if (closed_) return;
      closed_ = true;
      cancel = std::move(on_close_);
    }
    space_.NotifyAll();
    if (cancel) cancel();
  }

  net::steady_timer& wake() { return wake_; }

 private:
  void Wake() {
    net::post(io_, [self = shared_from_this()] { self->wake_.cancel(); });
  }

  net::any_io_executor io_;
  net::steady_timer wake_;  // I/O thread only
  Mutex mu_;
  CondVar space_;
  std::deque<std::string> queue_ ABSL_GUARDED_BY(mu_);
  std::size_t queued_ ABSL_GUARDED_BY(mu_) = 0;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  bool complete_ ABSL_GUARDED_BY(mu_) = false;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  std::function<void()> on_close_ ABSL_GUARDED_BY(mu_);
};

// Runs `work` on `pool` and resumes on the I/O thread with its result. `work` must not throw.
template <class T>
net::awaitable<T> RunOn(net::thread_pool& pool, net::io_context& io, std::function<T()> work) {
  struct Job {
    explicit Job(const net::any_io_executor& e) : done(e) {}
    net::steady_timer done;
    T result{};
  };
  auto job = std::make_shared<Job>(io.get_executor());
  job->done.expires_at(net::steady_timer::time_point::max());
  net::post(pool, [job, &io, work = std::move(work)]() {
    job->result = work();
    net::post(io, [job] { job->done.cancel(); });
  });
  error_code ec;
  co_await job->done.async_wait(net::redirect_error(net::use_awaitable, ec));
  co_return std::move(job->result);
}

// An address as text, IPv4 for an IPv4-mapped IPv6 one.
std::string AddressText(const net::ip::address& a) {
  if (a.is_v6() && a.to_v6().is_v4_mapped()) {
    return net::ip::make_address_v4(net::ip::v4_mapped, a.to_v6()).to_string();
  }
  return a.to_string();
}

// Who sent a request that came from `peer` with `forwarded` (its X-Forwarded-For values).
std::string ClientOf(const std::string& peer, std::string_view forwarded,
                     const std::set<std::string>& trusted_proxies) {
  if (forwarded.empty() || !trusted_proxies.contains(peer)) return peer;
  const auto comma = forwarded.rfind(',');
  std::string_view last = comma == std::string_view::npos ? forwarded : forwarded.substr(comma + 1);
  while (!last.empty() && (last.front() == ' ' || last.front() == '\t')) last.remove_prefix(1);
  while (!last.empty() && (last.back() == ' ' || last.back() == '\t')) last.remove_suffix(1);
  error_code ec;
  const net::ip::address a = net::ip::make_address(std::string(last), ec);
  return ec ? peer : AddressText(a);
}

// Runs `release` when it goes out of scope: what a connection's coroutine holds (I/O thread
// only) is given back however the coroutine ends, its frame destroyed with the server included.
class OnExit {
 public:
  OnExit() = default;
  explicit OnExit(std::function<void()> release) : release_(std::move(release)) {}
  OnExit(OnExit&& o) noexcept : release_(std::exchange(o.release_, nullptr)) {}
  OnExit& operator=(OnExit&& o) noexcept {
    if (this != &o) {
      Run();
      release_ = std::exchange(o.release_, nullptr);
    }
    return *this;
  }
  ~OnExit() { Run(); }
  void Run() {
    if (release_) std::exchange(release_, nullptr)();
  }

 private:
  std::function<void()> release_;
};

// What the HTTP server answers by itself (a request it could not read, a full house): plain text,
// with the same protections as the portal's pages.
Response ProtocolError(int status, const std::string& text) {
  Response r;
  r.status = status;
  r.content_type = "text/plain; charset=utf-8";
  r.body = text + "\n";
  r.Header("Content-Security-Policy", "default-src 'none'; frame-ancestors 'none'");
  r.Header("X-Content-Type-Options", "nosniff");
  r.Header("Cache-Control", "no-store");
  return r;
}

bool SplitHostPort(const std::string& listen, std::string& host, std::string& port) {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos || colon + 1 >= listen.size()) return false;
  host = listen.substr(0, colon);
  port = listen.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  return !host.empty() &&
         std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
         port.size() <= 5;
}

}  // namespace

const std::string& Request::Header(const std::string& lower_name) const {
  return Find(headers, lower_name);
}
const std::string& Request::Query(const std::string& name) const { return Find(query, name); }
const std::string& Request::Form(const std::string& name) const { return Find(form, name); }
const std::string& Request::Cookie(const std::string& name) const { return Find(cookies, name); }

bool UrlDecode(std::string_view in, std::string& out) { return Decode(in, out, true); }

bool IsUtf8(std::string_view text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::size_t n = 0;  // continuation bytes
    std::uint32_t code = 0, least = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      n = 1, code = c & 0x1F, least = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2, code = c & 0x0F, least = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3, code = c & 0x07, least = 0x10000;
    } else {
      return false;  // a continuation byte first, or 0xF8 and above
    }
    if (i + n >= text.size()) return false;  // cut short
    for (std::size_t k = 1; k <= n; ++k) {
      const auto b = static_cast<unsigned char>(text[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      code = (code << 6) | (b & 0x3F);
    }
    // Overlong forms, UTF-16 surrogates and code points past U+10FFFF are not UTF-8.
    if (code < least || (code >= 0xD800 && code <= 0xDFFF) || code > 0x10FFFF) return false;
    i += n + 1;
  }
  return true;
}

namespace {

// The first name or value of `fields` that is not UTF-8, or nullptr.
const std::string* NotUtf8(const std::map<std::string, std::string>& fields) {
  for (const auto& [name, value] : fields) {
    if (!IsUtf8(name)) return &name;
    if (!IsUtf8(value)) return &name;
  }
  return nullptr;
}

}  // namespace

std::string UrlEncode(std::string_view in) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : in) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

bool ParseUrlEncoded(std::string_view text, std::map<std::string, std::string>& out,
                     std::size_t max_fields) {
  std::size_t fields = 0;
  while (!text.empty()) {
    const auto amp = text.find('&');
    const std::string_view pair = text.substr(0, amp);
    text = amp == std::string_view::npos ? std::string_view() : text.substr(amp + 1);
    if (pair.empty()) continue;
    if (++fields > max_fields) return false;
    const auto eq = pair.find('=');
    std::string name, value;
    if (!UrlDecode(pair.substr(0, eq), name)) return false;
    if (eq != std::string_view::npos && !UrlDecode(pair.substr(eq + 1), value)) return false;
    out.emplace(std::move(name), std::move(value));
  }
  return true;
}

std::map<std::string, std::string> ParseCookies(std::string_view header) {
  std::map<std::string, std::string> out;
  std::set<std::string, std::less<>> repeated;
  for (std::size_t items = 0; !header.empty() && items < 2 * kMaxFields; ++items) {
    const auto semi = header.find(';');
    std::string_view item = header.substr(0, semi);
    header = semi == std::string_view::npos ? std::string_view() : header.substr(semi + 1);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0) continue;
    const std::string_view name = item.substr(0, eq);
    if (repeated.contains(name)) continue;
    // A name sent twice is neither: one of them may be a cookie another site set for a parent
    // domain (cookie tossing), and which one is the portal's own cannot be told.
    auto [it, fresh] = out.emplace(std::string(name), std::string(item.substr(eq + 1)));
    if (!fresh) {
      out.erase(it);
      repeated.emplace(name);
      continue;
    }
    if (out.size() >= kMaxFields) break;
  }
  return out;
}

struct HttpServer::Impl {
  Impl(HttpOptions o, Handler h)
      : options(std::move(o)),
        handler(std::move(h)),
        pool(static_cast<std::size_t>(std::max(1, options.handler_threads))),
        slow_pool(static_cast<std::size_t>(std::max(1, options.slow_lane.threads))) {}

  HttpOptions options;
  Handler handler;
  std::size_t largest_body = 0;
  // I/O thread only, and before `io`: destroying it ends the coroutines that hold these.
  std::size_t large_bodies_held = 0;  // from the check until the answer is written
  // The slow lane (HttpOptions::SlowLane): who runs, who waits in line, and each client's share.
  struct LaneClient {
    std::size_t running = 0;
    std::size_t admitted = 0;  // running or waiting
  };
  struct LaneWaiter {
    std::uint64_t ticket;
    std::string client;
    net::steady_timer* wake;
  };
  std::size_t lane_running = 0;
  std::uint64_t lane_tickets = 0;
  std::vector<LaneWaiter> lane_waiting;            // in the order they came
  std::map<std::string, LaneClient> lane_clients;  // only clients with some
  net::io_context io{1};
  tcp::acceptor acceptor{io};
  std::unique_ptr<net::ssl::context> tls;
  net::thread_pool pool;
  net::thread_pool slow_pool;
  std::thread io_thread;
  int port = 0;
  std::size_t connections = 0;  // I/O thread only
  std::atomic<bool> stopped{false};

  Mutex streams_mu;
  CondVar streams_changed;
  std::set<std::shared_ptr<StreamChannel>> streams ABSL_GUARDED_BY(streams_mu);
  std::size_t producers ABSL_GUARDED_BY(streams_mu) = 0;  // threads still running

  net::awaitable<void> Accept();
  template <class Stream>
  net::awaitable<void> Serve(Stream& stream, bool secure);
  // The body limit of a request for `path`, and the large-body slot it holds when the path may
  // send a large one and the caller may (asked on a handler thread).
  net::awaitable<std::size_t> BodyLimitFor(const std::string& path, const std::string& cookie,
                                           OnExit& slot);
  // The request as handlers see it, or the answer to a malformed one.
  std::variant<Request, Response> ToRequest(http::request<http::string_body>& msg, bool secure,
                                            const std::string& peer) const;
  // Runs the handler on its lane's threads; or the answer when the lane is full.
  net::awaitable<Response> Dispatch(std::shared_ptr<const Request> req);
  net::awaitable<Response> RunInSlowLane(std::shared_ptr<const Request> req,
                                         std::function<Response()> run);
  // Whether the slow lane has a free thread and `ticket` is next in line: the waiter whose client
  // has the fewest running, then the one that came first.
  bool LaneTurn(std::uint64_t ticket) const;
  void WakeLane();  // the waiters look again
  template <class Stream>
  net::awaitable<bool> Write(Stream& stream, const Request& req, Response response,
                             bool keep_alive);
  template <class Stream>
  net::awaitable<void> WriteStream(Stream& stream, Response response, unsigned version);
  // The answer to a request refused before any page saw it (malformed, too large, badly
  // framed), counted as every answer is (on_answer, with no path), and the connection closed.
  template <class Stream>
  net::awaitable<bool> Refuse(Stream& stream, const Request& refused, Response response) {
    if (options.on_answer) options.on_answer(refused, response.status);
    return Write(stream, refused, std::move(response), false);
  }
  net::awaitable<void> ServePlain(tcp::socket socket);
  net::awaitable<void> ServeTls(tcp::socket socket);
};

net::awaitable<void> HttpServer::Impl::Accept() {
  for (;;) {
    error_code ec;
    tcp::socket socket =
        co_await acceptor.async_accept(net::redirect_error(net::use_awaitable, ec));
    if (stopped || !acceptor.is_open()) co_return;
    if (ec) {
      // Out of descriptors, most likely: back off a little instead of spinning.
      net::steady_timer pause(io, std::chrono::milliseconds(50));
      co_await pause.async_wait(net::redirect_error(net::use_awaitable, ec));
      continue;
    }
    if (connections >= options.max_connections) {
      socket.close(ec);  // the client sees the connection refused and may try again
      continue;
    }
    ++connections;
    if (tls) {
      net::co_spawn(io, ServeTls(std::move(socket)), net::detached);
    } else {
      net::co_spawn(io, ServePlain(std::move(socket)), net::detached);
    }
  }
}

net::awaitable<void> HttpServer::Impl::ServePlain(tcp::socket socket) {
  struct Count {
    std::size_t& n;
    ~Count() { --n; }
  } count{connections};
  beast::tcp_stream stream(std::move(socket));
  co_await Serve(stream, false);
  // A lingering close: after an answer to a request that was refused part way (too large, say),
  // read what the client still sends for a moment, because closing with unread bytes resets the
  // connection and the client may lose the answer before it reads it.
  error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_send, ec);
  stream.expires_after(std::chrono::seconds(1));
  char discard[4096];
  for (std::size_t drained = 0; !ec && !stopped && drained < (256u << 10);) {
    drained += co_await stream.async_read_some(net::buffer(discard),
                                               net::redirect_error(net::use_awaitable, ec));
  }
}

net::awaitable<void> HttpServer::Impl::ServeTls(tcp::socket socket) {
  struct Count {
    std::size_t& n;
    ~Count() { --n; }
  } count{connections};
  beast::ssl_stream<beast::tcp_stream> stream(beast::tcp_stream(std::move(socket)), *tls);
  error_code ec;
  beast::get_lowest_layer(stream).expires_after(options.request_timeout);
  co_await stream.async_handshake(net::ssl::stream_base::server,
                                  net::redirect_error(net::use_awaitable, ec));
  if (ec) co_return;
  co_await Serve(stream, true);
  beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(2));
  co_await stream.async_shutdown(net::redirect_error(net::use_awaitable, ec));
}

template <class Stream>
net::awaitable<void> HttpServer::Impl::Serve(Stream& stream, bool secure) {
  beast::flat_buffer buffer;
  auto& lowest = beast::get_lowest_layer(stream);
  std::string peer;
  {
    error_code ec;
    const tcp::endpoint remote = lowest.socket().remote_endpoint(ec);
    if (!ec) peer = AddressText(remote.address());
  }
  for (bool first = true;; first = false) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(options.max_header_bytes));
    // The parser checks a Content-Length against its limit as the headers end, before the path
    // can choose one; so it starts at the largest, and the path's own is applied below.
    parser.body_limit(largest_body);
    error_code ec;
    // A kept-alive connection may wait for its next request; once it starts, the whole request
    // (headers and body) must come within request_timeout.
    lowest.expires_after(first ? options.request_timeout : options.idle_timeout);
    co_await http::async_read_header(stream, buffer, parser,
                                     net::redirect_error(net::use_awaitable, ec));
    // A body is framed by Content-Length, or by Transfer-Encoding of exactly "chunked" (RFC 9112
    // §6): any other coding, a list of them, the header twice, or both headers at once is
    // refused and the connection closed, or its body could be read as a next request that a proxy
    // in front never saw (request smuggling).
    bool bad_framing = false;
    if (!ec && parser.get().count(http::field::transfer_encoding) > 0) {
      const auto te = parser.get()[http::field::transfer_encoding];
      bad_framing = parser.get().count(http::field::transfer_encoding) > 1 ||
                    parser.get().count(http::field::content_length) > 0 ||
                    !beast::iequals(te, beast::string_view("chunked"));
    }
    Request refused;  // what an answer to a request refused unread is written for
    refused.secure = secure;
    if (bad_framing) {
      co_await Refuse(stream, refused,
                      ProtocolError(400,
                                    "Transfer-Encoding must be exactly 'chunked', alone, "
                                    "without a Content-Length."));
      co_return;
    }
    // Held until this request's answer is written.
    OnExit large_slot;
    if (!ec) {
      const auto raw = parser.get().target();
      const std::string_view target(raw.data(), raw.size());
      const std::size_t limit =
          co_await BodyLimitFor(std::string(target.substr(0, target.find('?'))),
                                std::string(parser.get()[http::field::cookie]), large_slot);
      if (stopped) co_return;
      if (parser.content_length() && *parser.content_length() > limit) {
        ec = http::error::body_limit;
      } else {
        parser.body_limit(limit);  // a chunked body is counted as it comes
        lowest.expires_after(options.request_timeout);
        co_await http::async_read(stream, buffer, parser,
                                  net::redirect_error(net::use_awaitable, ec));
      }
    }
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::eof ||
        ec == net::error::connection_reset || ec == net::error::operation_aborted || stopped) {
      co_return;
    }
    if (ec) {
      Response r =
          ec == http::error::body_limit ? ProtocolError(413, "The request's body is too large.")
          : ec == http::error::header_limit
              ? ProtocolError(431, "The request's headers are too large.")
              : ProtocolError(400, "The request is not valid HTTP/1.1: " + ec.message() + ".");
      co_await Refuse(stream, refused, std::move(r));
      co_return;
    }
    http::request<http::string_body> msg = parser.release();
    const unsigned version = msg.version();
    const bool keep_alive = msg.keep_alive();
    auto parsed = ToRequest(msg, secure, peer);
    if (Response* answer = std::get_if<Response>(&parsed)) {
      co_await Refuse(stream, refused, std::move(*answer));
      co_return;
    }
    auto req = std::make_shared<const Request>(std::move(std::get<Request>(parsed)));
    Response response = co_await Dispatch(req);
    if (options.on_answer) options.on_answer(*req, response.status);
    if (stopped) co_return;
    if (req->method == "HEAD" && response.stream) {
      response.stream = nullptr;  // HEAD: the head alone, no export or watch behind it
    }
    if (response.stream) {
      co_await WriteStream(stream, std::move(response), version);
      co_return;
    }
    if (!co_await Write(stream, *req, std::move(response), keep_alive) || !keep_alive) co_return;
  }
}

net::awaitable<std::size_t> HttpServer::Impl::BodyLimitFor(const std::string& path,
                                                           const std::string& cookie,
                                                           OnExit& slot) {
  auto large = options.large_bodies.find(path);
  // A large body only from a caller the portal would listen to (may_send_large_body, checked
  // again by the handler), and only a few at once: they are held whole in memory.
  if (large == options.large_bodies.end() ||
      large_bodies_held >= options.max_large_bodies_at_once) {
    co_return options.max_body_bytes;
  }
  ++large_bodies_held;
  slot = OnExit([this] { --large_bodies_held; });
  if (options.may_send_large_body) {
    // Named, not a temporary in the co_await's arguments: GCC 12 destroys such temporaries twice.
    std::function<bool()> check = [may = options.may_send_large_body, cookie]() {
      try {
        return may(cookie);
      } catch (const std::exception& e) {
        ops::Log(ops::Severity::kError, "large_body_check_failed",
                 std::string("the large-body check failed: ") + e.what());
        return false;
      }
    };
    const bool allowed = co_await RunOn<bool>(pool, io, std::move(check));
    if (!allowed) {
      slot.Run();
      co_return options.max_body_bytes;
    }
  }
  co_return large->second;
}

std::variant<Request, Response> HttpServer::Impl::ToRequest(http::request<http::string_body>& msg,
                                                            bool secure,
                                                            const std::string& peer) const {
  Request req;
  req.secure = secure;
  req.method = std::string(msg.method_string());
  const std::string_view target(msg.target().data(), msg.target().size());
  const auto question = target.find('?');
  bool ok = !target.empty() && target.front() == '/' &&
            Decode(target.substr(0, question), req.path, false) &&
            req.path.find('\0') == std::string::npos;
  if (ok && question != std::string_view::npos)
    ok = ParseUrlEncoded(target.substr(question + 1), req.query);
  std::size_t fields = 0;
  std::string forwarded;  // every X-Forwarded-For value, in order
  for (const auto& field : msg) {
    std::string name(field.name_string());
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (++fields > 2 * kMaxFields) {
      ok = false;
      break;
    }
    if (name == "x-forwarded-for")
      forwarded += (forwarded.empty() ? "" : ",") + std::string(field.value());
    req.headers.emplace(std::move(name), std::string(field.value()));
  }
  req.client = ClientOf(peer, forwarded, options.trusted_proxies);
  req.cookies = ParseCookies(req.Header("cookie"));
  req.body = std::move(msg.body());
  const std::string& type = req.Header("content-type");
  if (ok && type.rfind("application/x-www-form-urlencoded", 0) == 0) {
    ok = ParseUrlEncoded(req.body, req.form, kMaxFormFields);
  }
  if (!ok) return ProtocolError(400, "The request's address, query or form is malformed.");
  // Text reaches the server's proto3 strings, which must be UTF-8: refused here, naming where.
  const auto shown = [](const std::string& name) {
    return IsUtf8(name) ? name.substr(0, 40) : std::string("?");
  };
  if (!IsUtf8(req.path)) return ProtocolError(400, "The address is not UTF-8 text.");
  if (const std::string* q = NotUtf8(req.query)) {
    return ProtocolError(400, "The query field '" + shown(*q) + "' is not UTF-8 text.");
  }
  if (const std::string* f = NotUtf8(req.form)) {
    return ProtocolError(400, "The form field '" + shown(*f) + "' is not UTF-8 text.");
  }
  return req;
}

net::awaitable<Response> HttpServer::Impl::Dispatch(std::shared_ptr<const Request> req) {
  // Whatever answers, a failure is logged and answered, never let out of its thread.
  const auto guarded = [req](const std::function<Response()>& answer) {
    try {
      return answer();
    } catch (const std::exception& e) {
      const std::string path = req->path.substr(0, 200);
      ops::Log(ops::Severity::kError, "handler_failed",
               req->method + " " + path + " failed: " + e.what(),
               {{"method", req->method}, {"path", path}});
      return ProtocolError(500, "The portal failed on this request; it is logged.");
    }
  };
  if (req->method == "GET" || req->method == "HEAD") {
    if (const auto quick = options.on_io_thread.find(req->path);
        quick != options.on_io_thread.end()) {
      co_return guarded(quick->second);
    }
  }
  std::function<Response()> run = [this, req, guarded]() {
    return guarded([this, &req] { return handler(*req); });
  };
  const HttpOptions::SlowLane& lane = options.slow_lane;
  if (req->method != "POST" || !lane.paths.contains(req->path))
    co_return co_await RunOn<Response>(pool, io, std::move(run));
  co_return co_await RunInSlowLane(std::move(req), std::move(run));
}

net::awaitable<Response> HttpServer::Impl::RunInSlowLane(std::shared_ptr<const Request> req,
                                                         std::function<Response()> run) {
  const HttpOptions::SlowLane& lane = options.slow_lane;
  const std::string client = req->client;
  if (auto mine = lane_clients.find(client);
      mine != lane_clients.end() && mine->second.admitted >= lane.per_client) {
    Response busy = ProtocolError(
        429, "Too many sign-ins from your address are under way; wait for their answer.");
    busy.Header("Retry-After", "2");
    co_return busy;
  }
  if (lane_waiting.size() >= lane.max_waiting) {
    Response busy = ProtocolError(
        503, "The portal is signing in many people at once; try again in a few seconds.");
    busy.Header("Retry-After", "5");
    co_return busy;
  }
  // Released in the reverse order, however the coroutine ends.
  ++lane_clients[client].admitted;
  OnExit admitted([this, client] {
    if (--lane_clients[client].admitted == 0) lane_clients.erase(client);
  });
  net::steady_timer wake(io);
  const std::uint64_t ticket = lane_tickets++;
  lane_waiting.push_back({ticket, client, &wake});
  OnExit in_line([this, ticket] {
    std::erase_if(lane_waiting, [ticket](const LaneWaiter& w) { return w.ticket == ticket; });
    WakeLane();
  });
  while (!LaneTurn(ticket)) {
    wake.expires_at(net::steady_timer::time_point::max());
    error_code ec;
    co_await wake.async_wait(net::redirect_error(net::use_awaitable, ec));
    if (stopped) co_return ProtocolError(503, "The portal is stopping.");
  }
  in_line.Run();
  ++lane_running;
  ++lane_clients[client].running;
  OnExit running([this, client] {
    --lane_running;
    --lane_clients[client].running;
    WakeLane();
  });
  co_return co_await RunOn<Response>(slow_pool, io, std::move(run));
}

bool HttpServer::Impl::LaneTurn(std::uint64_t ticket) const {
  if (lane_running >= static_cast<std::size_t>(std::max(1, options.slow_lane.threads)))
    return false;
  const LaneWaiter* best = nullptr;
  std::size_t best_running = 0;
  for (const LaneWaiter& w : lane_waiting) {
    const auto it = lane_clients.find(w.client);
    const std::size_t running = it == lane_clients.end() ? 0 : it->second.running;
    if (best == nullptr || running < best_running) {
      best = &w;
      best_running = running;
    }
  }
  return best != nullptr && best->ticket == ticket;
}

void HttpServer::Impl::WakeLane() {
  if (stopped) return;  // the I/O thread is going away; nobody waits for an answer
  for (const LaneWaiter& w : lane_waiting) w.wake->cancel();
}

template <class Stream>
net::awaitable<bool> HttpServer::Impl::Write(Stream& stream, const Request& req, Response response,
                                             bool keep_alive) {
  http::response<http::string_body> res{static_cast<http::status>(response.status), 11};
  res.set(http::field::server, "emotion-web");
  res.set(http::field::content_type, response.content_type);
  for (auto& [name, value] : response.headers) res.insert(name, value);
  if (req.method == "HEAD") {
    res.content_length(response.body.size());
  } else {
    res.body() = std::move(response.body);
    res.prepare_payload();
  }
  res.keep_alive(keep_alive);
  error_code ec;
  beast::get_lowest_layer(stream).expires_after(options.write_timeout);
  co_await http::async_write(stream, res, net::redirect_error(net::use_awaitable, ec));
  co_return !ec;
}

template <class Stream>
net::awaitable<void> HttpServer::Impl::WriteStream(Stream& stream, Response response,
                                                   unsigned version) {
  error_code ec;
  auto& lowest = beast::get_lowest_layer(stream);
  std::shared_ptr<StreamChannel> channel;
  if (!stopped) {
    MutexLock lock(streams_mu);
    // Stop() sets `stopped` before it looks at `streams` under this lock: a stream registered
    // here is closed by it, one not registered never starts.
    if (!stopped && streams.size() < options.max_streams) {
      channel = std::make_shared<StreamChannel>(io.get_executor());
      streams.insert(channel);
      ++producers;
    }
  }
  if (!channel) {
    if (stopped) co_return;
    Response busy =
        ProtocolError(503, "Too many downloads and live views are open; try again shortly.");
    busy.headers.emplace_back("Retry-After", "5");
    co_await Write(stream, Request{}, std::move(busy), false);
    co_return;
  }
  // The producer starts before the head goes out: the head is small, and a client that is gone
  // by then only ends it sooner. Its thread lets go of everything it holds (the channel, whose
  // timer belongs to `io`, and the producer's own state, gRPC calls included) before it counts
  // itself out, so Stop() returns only when nothing of it is left.
  bool started = false;
  try {
    std::thread([this, channel, produce = std::move(response.stream)]() mutable {
      std::shared_ptr<StreamChannel> ch = std::move(channel);
      bool complete = false;
      try {
        auto run = std::move(produce);
        run(*ch);
        complete = true;
      } catch (const std::exception& e) {
        ops::Log(ops::Severity::kWarning, "stream_failed",
                 std::string("a streamed response failed: ") + e.what());
      }
      ch->Finish(complete);
      {
        MutexLock lock(streams_mu);
        streams.erase(ch);
      }
      ch.reset();
      MutexLock lock(streams_mu);
      --producers;
      streams_changed.NotifyAll();
    }).detach();
    started = true;
  } catch (const std::system_error& e) {
    MutexLock lock(streams_mu);
    streams.erase(channel);
    --producers;
    streams_changed.NotifyAll();
    ops::Log(ops::Severity::kError, "stream_thread_failed",
             std::string("no thread for a stream: ") + e.what());
  }
  if (!started) {
    co_await Write(stream, Request{},
                   ProtocolError(503, "The portal is out of threads; try again shortly."), false);
    co_return;
  }

  // HTTP/1.1 clients get chunks, so a body cut short shows (no last chunk); an HTTP/1.0 client
  // gets the bytes as they are, ended by the close.
  const bool chunked = version >= 11;
  http::response<http::empty_body> head{static_cast<http::status>(response.status),
                                        version >= 11 ? 11u : 10u};
  head.set(http::field::server, "emotion-web");
  head.set(http::field::content_type, response.content_type);
  for (auto& [name, value] : response.headers) head.insert(name, value);
  head.chunked(chunked);
  head.keep_alive(false);
  http::response_serializer<http::empty_body> serializer{head};
  lowest.expires_after(options.write_timeout);
  co_await http::async_write_header(stream, serializer,
                                    net::redirect_error(net::use_awaitable, ec));
  auto write = [&](const std::string& data) -> net::awaitable<void> {
    lowest.expires_after(options.write_timeout);
    if (chunked) {
      co_await net::async_write(stream, http::make_chunk(net::buffer(data)),
                                net::redirect_error(net::use_awaitable, ec));
    } else {
      co_await net::async_write(stream, net::buffer(data),
                                net::redirect_error(net::use_awaitable, ec));
    }
  };
  while (!ec && !stopped) {
    bool finished = false, complete = false;
    std::string data = channel->TakeQueued(finished, complete);
    if (!data.empty()) {
      co_await write(data);
      continue;
    }
    if (finished) {
      // A producer that failed part way gets no last chunk: the client sees the body cut short.
      if (complete && chunked) {
        lowest.expires_after(options.write_timeout);
        co_await net::async_write(stream, http::make_chunk_last(),
                                  net::redirect_error(net::use_awaitable, ec));
      }
      break;
    }
    error_code wait;
    channel->wake().expires_after(options.keepalive_every);
    co_await channel->wake().async_wait(net::redirect_error(net::use_awaitable, wait));
    if (!wait && !response.keepalive.empty()) co_await write(response.keepalive);
  }
  channel->Close();
}

Result<std::unique_ptr<HttpServer>> HttpServer::Start(const HttpOptions& options, Handler handler) {
  auto impl = std::make_unique<Impl>(options, std::move(handler));
  impl->largest_body = options.max_body_bytes;
  for (const auto& [path, limit] : options.large_bodies)
    impl->largest_body = std::max(impl->largest_body, limit);
  std::string host, port;
  if (!SplitHostPort(options.listen, host, port)) {
    return Status::InvalidArgument("--listen " + options.listen + ": expected HOST:PORT");
  }
  if (options.tls_cert_pem.empty() != options.tls_key_pem.empty()) {
    return Status::InvalidArgument("TLS needs both a certificate and its key");
  }
  try {
    if (!options.tls_cert_pem.empty()) {
      impl->tls = std::make_unique<net::ssl::context>(net::ssl::context::tls_server);
      impl->tls->set_options(net::ssl::context::default_workarounds | net::ssl::context::no_sslv2 |
                             net::ssl::context::no_sslv3 | net::ssl::context::no_tlsv1 |
                             net::ssl::context::no_tlsv1_1 | net::ssl::context::single_dh_use);
      impl->tls->use_certificate_chain(net::buffer(options.tls_cert_pem));
      impl->tls->use_private_key(net::buffer(options.tls_key_pem), net::ssl::context::pem);
    }
  } catch (const boost::system::system_error& e) {
    return Status::InvalidArgument(std::string("the TLS certificate or key does not load: ") +
                                   e.what());
  }
  error_code ec;
  tcp::resolver resolver(impl->io);
  auto endpoints =
      resolver.resolve(host, port, tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || endpoints.empty()) {
    return Status::InvalidArgument("--listen " + options.listen + ": " +
                                   (ec ? ec.message() : "no address"));
  }
  const tcp::endpoint endpoint = *endpoints.begin();
  impl->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl->acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(endpoint, ec);
  if (!ec) impl->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) return Status::Io("cannot listen on " + options.listen + ": " + ec.message());
  impl->port = impl->acceptor.local_endpoint().port();
  Impl* self = impl.get();
  net::co_spawn(impl->io, self->Accept(), net::detached);
  impl->io_thread = std::thread([self] { self->io.run(); });
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HttpServer::~HttpServer() { Stop(); }

int HttpServer::port() const { return impl_->port; }

void HttpServer::Stop() {
  Impl& s = *impl_;
  if (s.stopped.exchange(true)) return;
  net::post(s.io, [&s] {
    error_code ec;
    s.acceptor.close(ec);
  });
  {
    // A stream registers under streams_mu and not once `stopped` is set, so none is missed here.
    std::set<std::shared_ptr<StreamChannel>> open;
    {
      MutexLock lock(s.streams_mu);
      open = s.streams;
    }
    for (const auto& channel : open) channel->Close();
  }
  s.pool.join();
  s.slow_pool.join();
  {
    MutexLock lock(s.streams_mu);
    s.streams_changed.Wait(
        lock, [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(s.streams_mu) { return s.producers == 0; });
  }
  s.io.stop();
  if (s.io_thread.joinable()) s.io_thread.join();
}

std::size_t HttpServer::open_streams() const {
  MutexLock lock(impl_->streams_mu);
  return impl_->streams.size();
}

}  // namespace emotion::web
