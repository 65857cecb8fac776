// A small HTTP/1.1 client for the portal's tests that keeps cookies as a browser does (Set-Cookie
// with Max-Age=0 removes one), so a test signs in, follows its own CSRF tokens and reads pages.
// Plain HTTP on loopback only; the event stream is read raw (ReadEvents).
#pragma once

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <functional>
#include <map>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "http.h"

namespace emotion::testing {

struct HttpReply {
  int status = 0;
  std::multimap<std::string, std::string> headers;  // names in lower case
  std::string body;

  std::string Header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
  std::vector<std::string> All(const std::string& name) const {
    std::vector<std::string> out;
    for (auto [it, end] = headers.equal_range(name); it != end; ++it) out.push_back(it->second);
    return out;
  }
};

class WebClient {
 public:
  explicit WebClient(int port) : port_(port) {}

  HttpReply Get(const std::string& target, const std::map<std::string, std::string>& extra = {}) {
    return Send("GET", target, "", "", extra);
  }
  HttpReply PostForm(const std::string& target,
                     const std::vector<std::pair<std::string, std::string>>& form,
                     const std::map<std::string, std::string>& extra = {}) {
    std::string body;
    for (const auto& [k, v] : form) body += (body.empty() ? "" : "&") + Encode(k) + "=" + Encode(v);
    return Send("POST", target, body, "application/x-www-form-urlencoded", extra);
  }
  HttpReply Send(const std::string& method, const std::string& target, const std::string& body,
                 const std::string& content_type,
                 const std::map<std::string, std::string>& extra = {}) {
    namespace http = boost::beast::http;
    boost::asio::io_context io;
    boost::beast::tcp_stream stream(io);
    stream.connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"),
                                                  static_cast<unsigned short>(port_)));
    stream.expires_after(std::chrono::seconds(60));
    http::request<http::string_body> req{http::string_to_verb(method), target, 11};
    req.set(http::field::host, "127.0.0.1:" + std::to_string(port_));
    if (!cookies_.empty()) req.set(http::field::cookie, CookieHeader());
    if (!content_type.empty()) req.set(http::field::content_type, content_type);
    for (const auto& [k, v] : extra) req.set(k, v);
    req.body() = body;
    req.prepare_payload();
    http::write(stream, req);
    boost::beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(512u << 20);
    if (method == "HEAD") parser.skip(true);
    http::read(stream, buffer, parser);
    auto& res = parser.get();
    HttpReply reply;
    reply.status = static_cast<int>(res.result_int());
    for (const auto& f : res) {
      std::string name(f.name_string());
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      reply.headers.emplace(name, std::string(f.value()));
    }
    reply.body = std::move(res.body());
    for (const std::string& set : reply.All("set-cookie")) Remember(set);
    return reply;
  }

  // The hidden CSRF field of a page's first form.
  static std::string Csrf(const std::string& page) {
    std::smatch m;
    static const std::regex re("name=\"csrf\" value=\"([0-9a-f]+)\"");
    return std::regex_search(page, m, re) ? m[1].str() : std::string();
  }

  std::map<std::string, std::string>& cookies() { return cookies_; }
  int port() const { return port_; }

  static std::string Encode(const std::string& s) { return web::UrlEncode(s); }

  std::string CookieHeader() const {
    std::string h;
    for (const auto& [k, v] : cookies_) h += (h.empty() ? "" : "; ") + k + "=" + v;
    return h;
  }

 private:
  void Remember(const std::string& set) {
    const auto eq = set.find('=');
    const auto semi = set.find(';');
    if (eq == std::string::npos) return;
    const std::string name = set.substr(0, eq);
    const std::string value =
        set.substr(eq + 1, semi == std::string::npos ? std::string::npos : semi - eq - 1);
    if (set.find("Max-Age=0") != std::string::npos || value.empty()) {
      cookies_.erase(name);
    } else {
      cookies_[name] = value;
    }
  }

  int port_;
  std::map<std::string, std::string> cookies_;
};

// Opens `target` as an event stream with the client's cookies and hands each event (name, data)
// to `on_event` until it returns false, the stream ends or `timeout` passes. Returns the status
// line.
inline std::string ReadEvents(
    WebClient& client, const std::string& target, std::chrono::milliseconds timeout,
    const std::function<bool(const std::string&, const std::string&)>& on_event) {
  namespace net = boost::asio;
  net::io_context io;
  boost::beast::tcp_stream stream(io);
  stream.connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"),
                                        static_cast<unsigned short>(client.port())));
  const std::string req =
      "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(client.port()) +
      "\r\nAccept: text/event-stream\r\nCookie: " + client.CookieHeader() + "\r\n\r\n";
  stream.expires_after(timeout);
  net::write(stream, net::buffer(req));
  std::string text, status;
  char buf[16384];
  std::size_t scanned = 0;
  for (;;) {
    boost::system::error_code ec;
    const std::size_t n = stream.read_some(net::buffer(buf), ec);
    if (ec) return status;
    text.append(buf, n);
    if (status.empty() && text.find("\r\n") != std::string::npos)
      status = text.substr(0, text.find("\r\n"));
    // "event: NAME\ndata: DATA\n\n"; the chunk framing between events is skipped over. (Not
    // std::regex: it recurses per character, and a frame event is far longer than its stack.)
    for (;;) {
      const std::size_t at = text.find("event: ", scanned);
      if (at == std::string::npos) break;
      const std::size_t data = text.find("\ndata: ", at);
      const std::size_t end = data == std::string::npos ? data : text.find("\n\n", data);
      if (end == std::string::npos) break;
      if (!on_event(text.substr(at + 7, data - at - 7), text.substr(data + 7, end - data - 7)))
        return status;
      scanned = end + 2;
    }
  }
}

}  // namespace emotion::testing
