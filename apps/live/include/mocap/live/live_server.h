// The live console's web server: the page's files, a small HTTP API
// (playback data, downloads) and one WebSocket per browser, on civetweb's
// threads. Sending never blocks the caller: each client has a bounded queue
// drained by a thread of its own, so a browser that stops reading loses
// messages (counted) while capture and the other clients go on.
//
// Security: it binds to 127.0.0.1 unless told otherwise; with a token every
// request and WebSocket must carry ?token= (or the cookie the page gets with
// it, which its module imports need); a WebSocket whose Origin is not
// this server is refused (a page elsewhere in the browser cannot drive the
// station), and on loopback a Host other than 127.0.0.1/localhost is
// refused too (DNS rebinding).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/core/status.h"

namespace mocap::live {

struct LiveServerOptions {
  std::string listen_address = "127.0.0.1";  // an IPv4 address; 0.0.0.0 = every interface
  int port = 8080;                           // 0: a free port (see LiveServer::port)
  std::string token;                         // when not empty, required as ?token= on every request
  std::filesystem::path web_dir;             // the page: index.html and its modules (/app/...)
  std::filesystem::path vendor_dir;  // node_modules: /vendor/three/... -> vendor_dir/three/...
  int client_queue_messages = 64;    // messages waiting per client before drops
  int max_clients = 32;              // WebSockets at once; more are refused
  std::size_t max_message_bytes = 64 * 1024;  // from a client; longer ones are refused
};
Status ValidateLiveServerOptions(const LiveServerOptions& options);

struct ClientStats {
  int id = 0;
  std::string address;
  std::int64_t sent = 0;     // messages written to the socket
  std::int64_t dropped = 0;  // left out: the client's queue was full
};

struct ServerStats {
  std::int64_t connections = 0;   // WebSockets accepted so far
  std::int64_t refused = 0;       // WebSockets and requests refused (origin, token, host, limit)
  std::int64_t bad_messages = 0;  // from clients: binary, oversized, fragmented
  // Clients whose socket stopped taking data (gone, or not reading until the
  // send timeout): disconnected.
  std::int64_t write_failures = 0;
  std::int64_t dropped_total = 0;    // messages dropped, every client so far
  std::vector<ClientStats> clients;  // connected now
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::string download_name;  // non-empty: sent as an attachment with this name
  std::string cookie;         // non-empty: a Set-Cookie header
};

// A plain-text answer (errors).
inline HttpResponse TextResponse(int status, std::string text) {
  return {status, "text/plain; charset=utf-8", std::move(text) + "\n", "", ""};
}

struct LiveServerHandlers {
  std::function<void(int client_id)> connected;  // send the hello from here
  // A text message (at most max_message_bytes, valid UTF-8 not checked).
  std::function<void(int client_id, std::string_view text)> message;
  std::function<void(int client_id)> disconnected;
  // GET /api/<path> (path without the prefix, URL-decoded, no query).
  std::function<HttpResponse(std::string_view path)> api;
};

class LiveServer {
 public:
  // Fails naming the address when it cannot listen (port in use, bad
  // address) or on invalid options.
  static Result<std::unique_ptr<LiveServer>> Start(const LiveServerOptions& options,
                                                   LiveServerHandlers handlers);
  ~LiveServer();  // closes every connection and joins the server's threads
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  int port() const;
  // What to open: http://ADDRESS:PORT/ (with ?token=... when there is one).
  std::string Url() const;

  // Queue a text message for every client / one client; never blocks.
  void Broadcast(const std::shared_ptr<const std::string>& message);
  void Send(int client_id, const std::shared_ptr<const std::string>& message);
  // Frame messages: one for display (`display`) goes to every client, the
  // others only to clients that asked for every frame set (the data API).
  void BroadcastFrame(const std::shared_ptr<const std::string>& message, bool display);
  void SetEveryFrame(int client_id, bool every);
  bool WantsEveryFrame() const;  // some client takes every frame set
  ServerStats Stats() const;

  struct Impl;

 private:
  explicit LiveServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Pure parts, tested on their own.
// The value of `key` in a query string ("a=1&token=x"), URL-decoded; "" if absent.
std::string QueryValue(std::string_view query, std::string_view key);
// The value of cookie `name` in a Cookie header ("a=1; mocap_token=x"); "" if absent.
std::string CookieValue(std::string_view cookies, std::string_view name);
// Whether an Origin header ("http://127.0.0.1:8080") names `host` (the
// request's Host header, "127.0.0.1:8080"); a missing Origin (not a
// browser) is allowed.
bool OriginMatchesHost(std::string_view origin, std::string_view host);
// A request path under a served root: "" for anything that could leave it
// ("..", "\\", NUL, a leading "/" after the prefix) or is empty.
std::string SafeRelativePath(std::string_view path);
std::string ContentTypeOf(const std::filesystem::path& file);

}  // namespace mocap::live
