#include "mocap/live/live_server.h"

#include <arpa/inet.h>
#include <civetweb.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <thread>

#include "mocap/core/file_io.h"

namespace mocap::live {
namespace {

namespace fs = std::filesystem;
using Message = std::shared_ptr<const std::string>;

// One browser: its queue and the thread that writes it out.
struct Client {
  int id = 0;
  mg_connection* conn = nullptr;
  std::string address;
  std::size_t capacity = 0;
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<Message> queue;
  bool closing = false;
  std::atomic<bool> every_frame{false};  // the data API: every frame set, not display rate
  std::atomic<std::int64_t> sent{0};
  std::atomic<std::int64_t> dropped{0};
  std::atomic<std::int64_t>* write_failures = nullptr;  // the server's count
  std::thread sender;

  void Offer(const Message& message) {
    {
      std::lock_guard lock(mutex);
      // Closing: its socket failed (a client that stopped reading times
      // out); what it would have been sent is lost, and counted.
      if (closing || queue.size() >= capacity) {
        dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      queue.push_back(message);
    }
    wake.notify_one();
  }

  void Drain() {
    for (;;) {
      Message message;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return closing || !queue.empty(); });
        if (closing) return;
        message = std::move(queue.front());
        queue.pop_front();
      }
      mg_lock_connection(conn);
      const int written =
          mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_TEXT, message->data(), message->size());
      mg_unlock_connection(conn);
      if (written <= 0) {
        // The peer is gone, or stopped reading until the socket's send
        // timeout: civetweb closes the connection; until then its messages
        // are dropped and counted.
        write_failures->fetch_add(1);
        std::lock_guard lock(mutex);
        closing = true;
        dropped.fetch_add(1 + static_cast<std::int64_t>(queue.size()));
        queue.clear();
        return;
      }
      sent.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void Close() {
    {
      std::lock_guard lock(mutex);
      closing = true;
      queue.clear();
    }
    wake.notify_one();
    if (sender.joinable()) sender.join();
  }
};

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string UrlDecode(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '+') {
      out += ' ';
    } else if (text[i] == '%' && i + 2 < text.size() && HexValue(text[i + 1]) >= 0 &&
               HexValue(text[i + 2]) >= 0) {
      out += static_cast<char>(HexValue(text[i + 1]) * 16 + HexValue(text[i + 2]));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

// Constant time in the token's length: the comparison does not tell an
// attacker how many leading characters were right.
bool SameToken(std::string_view given, std::string_view expected) {
  unsigned diff = given.size() == expected.size() ? 0u : 1u;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    diff |= static_cast<unsigned char>(expected[i]) ^
            static_cast<unsigned char>(i < given.size() ? given[i] : 0);
  }
  return diff == 0;
}

std::string HostPart(std::string_view host_and_port) {
  const std::size_t colon = host_and_port.rfind(':');
  return std::string(colon == std::string_view::npos ? host_and_port
                                                     : host_and_port.substr(0, colon));
}

}  // namespace

std::string CookieValue(std::string_view cookies, std::string_view name) {
  while (!cookies.empty()) {
    const std::size_t semi = cookies.find(';');
    std::string_view pair = cookies.substr(0, semi);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    const std::size_t eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name) {
      return std::string(pair.substr(eq + 1));
    }
    if (semi == std::string_view::npos) break;
    cookies.remove_prefix(semi + 1);
  }
  return "";
}

struct LiveServer::Impl {
  LiveServerOptions options;
  LiveServerHandlers handlers;
  mg_context* context = nullptr;
  int port = 0;
  mutable std::mutex clients_mutex;
  std::map<int, std::shared_ptr<Client>> clients;
  int next_id = 1;
  int reserved = 0;  // WebSockets accepted at handshake and not yet closed
  std::atomic<std::int64_t> connections{0};
  std::atomic<std::int64_t> refused{0};
  std::atomic<std::int64_t> bad_messages{0};
  std::atomic<std::int64_t> write_failures{0};
  std::atomic<std::int64_t> dropped_by_gone{0};  // messages lost to clients now gone

  // Token and Host checks shared by requests and WebSockets; the reason
  // when refused, else "".
  std::string Refusal(const mg_connection* conn) const {
    const mg_request_info* info = mg_get_request_info(conn);
    const char* cookie = mg_get_header(conn, "Cookie");
    if (!options.token.empty() &&
        !SameToken(QueryValue(info->query_string ? info->query_string : "", "token"),
                   options.token) &&
        !SameToken(CookieValue(cookie ? cookie : "", "mocap_token"), options.token)) {
      return "a token is needed (open the address mocap live printed)";
    }
    if (options.listen_address == "127.0.0.1") {
      const char* host = mg_get_header(conn, "Host");
      const std::string name = HostPart(host ? host : "");
      if (name != "127.0.0.1" && name != "localhost") return "unexpected Host header";
    }
    return "";
  }

  int HandleRequest(mg_connection* conn);
  HttpResponse Respond(const std::string& uri) const;
  static HttpResponse FileResponse(const fs::path& root, std::string_view relative);
  void Reply(mg_connection* conn, const HttpResponse& response);
};

namespace {

LiveServer::Impl* ImplOf(const mg_connection* conn) {
  return static_cast<LiveServer::Impl*>(mg_get_request_info(conn)->user_data);
}

// Written by hand: civetweb 1.15's mg_send_http_error crashed here on a
// 404 from a request handler (printf of its own error page).
void SendError(mg_connection* conn, int status, const std::string& message) {
  const std::string body = message + "\n";
  const std::string head = "HTTP/1.1 " + std::to_string(status) +
                           (status == 403   ? " Forbidden"
                            : status == 404 ? " Not Found"
                                            : " Error") +
                           "\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: " +
                           std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n";
  mg_write(conn, head.data(), head.size());
  mg_write(conn, body.data(), body.size());
}

int OnRequest(mg_connection* conn, void*) { return ImplOf(conn)->HandleRequest(conn); }

int OnWebSocketConnect(const mg_connection* const_conn, void*) {
  LiveServer::Impl* impl = ImplOf(const_conn);
  // civetweb hands the handshake's connection as const; answering it with
  // an HTTP error is what a refusal needs, so the const is dropped here.
  auto* conn = const_cast<mg_connection*>(const_conn);
  std::string refusal = impl->Refusal(const_conn);
  if (refusal.empty()) {
    const char* origin = mg_get_header(const_conn, "Origin");
    const char* host = mg_get_header(const_conn, "Host");
    if (!OriginMatchesHost(origin ? origin : "", host ? host : "")) {
      refusal = "WebSocket from another origin refused";
    }
  }
  if (refusal.empty()) {
    // Reserved now, not at Ready: handshakes at once cannot pass the limit.
    std::lock_guard lock(impl->clients_mutex);
    if (impl->reserved >= impl->options.max_clients) {
      refusal = "too many clients";
    } else {
      impl->reserved++;
    }
  }
  if (refusal.empty()) return 0;
  impl->refused.fetch_add(1);
  SendError(conn, 403, refusal);
  return 1;
}

void OnWebSocketReady(mg_connection* conn, void*) {
  LiveServer::Impl* impl = ImplOf(conn);
  auto client = std::make_shared<Client>();
  client->conn = conn;
  client->address = mg_get_request_info(conn)->remote_addr;
  client->capacity = static_cast<std::size_t>(impl->options.client_queue_messages);
  client->write_failures = &impl->write_failures;
  {
    std::lock_guard lock(impl->clients_mutex);
    client->id = impl->next_id++;
    impl->clients[client->id] = client;
  }
  mg_set_user_connection_data(conn, client.get());
  client->sender = std::thread([c = client.get()] { c->Drain(); });
  impl->connections.fetch_add(1);
  if (impl->handlers.connected) impl->handlers.connected(client->id);
}

int OnWebSocketData(mg_connection* conn, int bits, char* data, std::size_t length, void*) {
  LiveServer::Impl* impl = ImplOf(conn);
  auto* client = static_cast<Client*>(mg_get_user_connection_data(conn));
  const int opcode = bits & 0x0f;
  const bool final_frame = (bits & 0x80) != 0;
  switch (opcode) {
    case MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE:
      return 0;
    case MG_WEBSOCKET_OPCODE_PING:
      mg_lock_connection(conn);
      mg_websocket_write(conn, MG_WEBSOCKET_OPCODE_PONG, data, length);
      mg_unlock_connection(conn);
      return 1;
    case MG_WEBSOCKET_OPCODE_PONG:
      return 1;
    case MG_WEBSOCKET_OPCODE_TEXT:
      if (final_frame && length <= impl->options.max_message_bytes) {
        if (client != nullptr && impl->handlers.message) {
          impl->handlers.message(client->id, std::string_view(data, length));
        }
        return 1;
      }
      break;
    default:
      break;
  }
  // Binary, fragmented or oversized: counted and answered, the connection stays.
  impl->bad_messages.fetch_add(1);
  if (client != nullptr) {
    client->Offer(std::make_shared<const std::string>(
        R"({"type":"reply","id":null,"ok":false,"message":"only text messages of at most )" +
        std::to_string(impl->options.max_message_bytes) + R"( bytes, unfragmented"})"));
  }
  return 1;
}

void OnWebSocketClose(const mg_connection* conn, void*) {
  LiveServer::Impl* impl = ImplOf(conn);
  auto* raw = static_cast<Client*>(mg_get_user_connection_data(conn));
  if (raw == nullptr) {  // accepted at the handshake but never ready: its slot is free
    std::lock_guard lock(impl->clients_mutex);
    if (impl->reserved > static_cast<int>(impl->clients.size())) impl->reserved--;
    return;
  }
  std::shared_ptr<Client> client;
  {
    std::lock_guard lock(impl->clients_mutex);
    auto it = impl->clients.find(raw->id);
    if (it == impl->clients.end()) return;
    client = it->second;
    impl->clients.erase(it);
    impl->reserved--;
  }
  client->Close();  // joins the sender before civetweb frees the connection
  {
    std::lock_guard lock(impl->clients_mutex);  // with Stats' sum
    impl->dropped_by_gone.fetch_add(client->dropped.load());
  }
  if (impl->handlers.disconnected) impl->handlers.disconnected(client->id);
}

}  // namespace

int LiveServer::Impl::HandleRequest(mg_connection* conn) {
  const mg_request_info* info = mg_get_request_info(conn);
  if (const std::string refusal = Refusal(conn); !refusal.empty()) {
    refused.fetch_add(1);
    SendError(conn, 403, refusal);
    return 403;
  }
  if (std::string_view(info->request_method) != "GET") {
    SendError(conn, 405, "only GET");
    return 405;
  }
  const std::string uri = info->local_uri_raw ? info->local_uri_raw : "";
  // civetweb's workers have small stacks (Debian's build): the file reading
  // and the API's parsing run on a thread of the usual size.
  HttpResponse response = std::async(std::launch::async, [this, &uri] {
                            try {
                              return Respond(uri);
                            } catch (const std::exception& e) {  // bad_alloc, json
                              return TextResponse(500, e.what());
                            }
                          }).get();
  if (uri == "/" && !options.token.empty()) {
    // The page's module imports cannot carry ?token=: a cookie does, for
    // this site only.
    response.cookie = "mocap_token=" + options.token + "; Path=/; HttpOnly; SameSite=Strict";
  }
  Reply(conn, response);
  return response.status;
}

HttpResponse LiveServer::Impl::Respond(const std::string& uri) const {
  if (uri == "/" || uri == "/index.html") return FileResponse(options.web_dir, "index.html");
  if (uri.starts_with("/app/")) return FileResponse(options.web_dir, uri.substr(5));
  if (uri.starts_with("/vendor/three/")) {
    return FileResponse(options.vendor_dir / "three", uri.substr(14));
  }
  if (uri.starts_with("/api/") && handlers.api) return handlers.api(uri.substr(5));
  return TextResponse(404, "not found");
}

HttpResponse LiveServer::Impl::FileResponse(const fs::path& root, std::string_view relative) {
  const std::string safe = SafeRelativePath(relative);
  std::error_code error;
  if (safe.empty() || !fs::is_regular_file(root / safe, error))
    return TextResponse(404, "not found");
  const Result<std::string> body = ReadInputFile(root / safe, "page file");
  if (!body.ok()) return TextResponse(500, body.status().message());
  HttpResponse response;
  response.content_type = ContentTypeOf(root / safe);
  response.body = *body;
  return response;
}

void LiveServer::Impl::Reply(mg_connection* conn, const HttpResponse& response) {
  std::string headers = "HTTP/1.1 " + std::to_string(response.status) + " " +
                        (response.status == 200   ? "OK"
                         : response.status == 403 ? "Forbidden"
                         : response.status == 404 ? "Not Found"
                                                  : "Error") +
                        "\r\nContent-Type: " + response.content_type +
                        "\r\nContent-Length: " + std::to_string(response.body.size()) +
                        "\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n";
  if (!response.download_name.empty()) {
    headers += "Content-Disposition: attachment; filename=\"" + response.download_name + "\"\r\n";
  }
  if (!response.cookie.empty()) headers += "Set-Cookie: " + response.cookie + "\r\n";
  headers += "Connection: close\r\n\r\n";
  mg_write(conn, headers.data(), headers.size());
  mg_write(conn, response.body.data(), response.body.size());
}

Status ValidateLiveServerOptions(const LiveServerOptions& options) {
  if (options.port < 0 || options.port > 65535) {
    return InvalidArgumentError("--port: " + std::to_string(options.port) + " is not 0..65535");
  }
  // civetweb takes an address it cannot parse as "every interface": never
  // let a typo open the station to the network.
  in_addr parsed{};
  if (inet_pton(AF_INET, options.listen_address.c_str(), &parsed) != 1) {
    return InvalidArgumentError("--listen " + options.listen_address +
                                ": not an IPv4 address (e.g. 127.0.0.1, 192.168.1.20, 0.0.0.0)");
  }
  if (options.listen_address != "127.0.0.1" && options.token.empty()) {
    return InvalidArgumentError("--listen " + options.listen_address +
                                ": a token is needed beyond 127.0.0.1");
  }
  if (options.client_queue_messages < 1 || options.max_clients < 1 ||
      options.max_message_bytes < 64) {
    return InvalidArgumentError("live server: queue, client and message limits must be positive");
  }
  if (!fs::is_regular_file(options.web_dir / "index.html")) {
    return NotFoundError("live console page: no index.html in '" + options.web_dir.string() + "'");
  }
  if (!fs::is_regular_file(options.vendor_dir / "three" / "build" / "three.module.js")) {
    return NotFoundError("live console: three.js is not installed in '" +
                         options.vendor_dir.string() + "' (run bash scripts/setup.sh)");
  }
  return Status::Ok();
}

Result<std::unique_ptr<LiveServer>> LiveServer::Start(const LiveServerOptions& options,
                                                      LiveServerHandlers handlers) {
  MOCAP_RETURN_IF_ERROR(ValidateLiveServerOptions(options));
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->handlers = std::move(handlers);
  const std::string ports = options.listen_address + ":" + std::to_string(options.port);
  // Each WebSocket holds a worker thread for its lifetime: room for every
  // client plus page requests.
  const std::string threads = std::to_string(options.max_clients + 8);
  const char* config[] = {"listening_ports",
                          ports.c_str(),
                          "num_threads",
                          threads.c_str(),
                          "enable_websocket_ping_pong",
                          "yes",
                          "websocket_timeout_ms",
                          "2000",
                          "request_timeout_ms",
                          "5000",
                          nullptr};
  mg_callbacks callbacks{};
  mg_init_library(0);
  impl->context = mg_start(&callbacks, impl.get(), config);
  if (impl->context == nullptr) {
    return UnavailableError("live server: cannot listen on " + ports +
                            " (in use, or not an address of this machine)");
  }
  mg_set_request_handler(impl->context, "/", OnRequest, nullptr);
  mg_set_websocket_handler(impl->context, "/ws", OnWebSocketConnect, OnWebSocketReady,
                           OnWebSocketData, OnWebSocketClose, nullptr);
  mg_server_port port{};
  if (mg_get_server_ports(impl->context, 1, &port) == 1) impl->port = port.port;
  return std::unique_ptr<LiveServer>(new LiveServer(std::move(impl)));
}

LiveServer::LiveServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LiveServer::~LiveServer() {
  if (impl_->context != nullptr) mg_stop(impl_->context);
  std::map<int, std::shared_ptr<Client>> left;
  {
    std::lock_guard lock(impl_->clients_mutex);
    left.swap(impl_->clients);
  }
  for (auto& [id, client] : left) client->Close();
}

int LiveServer::port() const { return impl_->port; }

std::string LiveServer::Url() const {
  std::string host = impl_->options.listen_address;
  if (host == "0.0.0.0") {  // every interface: the machine's name is what others type
    char name[256] = {};
    host = gethostname(name, sizeof name - 1) == 0 && name[0] != '\0' ? name : "HOST";
  }
  std::string url = "http://" + host + ":" + std::to_string(impl_->port) + "/";
  if (!impl_->options.token.empty()) url += "?token=" + impl_->options.token;
  return url;
}

void LiveServer::Broadcast(const Message& message) {
  std::vector<std::shared_ptr<Client>> clients;
  {
    std::lock_guard lock(impl_->clients_mutex);
    for (auto& [id, client] : impl_->clients) clients.push_back(client);
  }
  for (auto& client : clients) client->Offer(message);
}

void LiveServer::BroadcastFrame(const Message& message, bool display) {
  std::vector<std::shared_ptr<Client>> clients;
  {
    std::lock_guard lock(impl_->clients_mutex);
    for (auto& [id, client] : impl_->clients) {
      if (display || client->every_frame.load(std::memory_order_relaxed)) clients.push_back(client);
    }
  }
  for (auto& client : clients) client->Offer(message);
}

void LiveServer::SetEveryFrame(int client_id, bool every) {
  std::lock_guard lock(impl_->clients_mutex);
  auto it = impl_->clients.find(client_id);
  if (it != impl_->clients.end()) it->second->every_frame.store(every);
}

bool LiveServer::WantsEveryFrame() const {
  std::lock_guard lock(impl_->clients_mutex);
  for (const auto& [id, client] : impl_->clients) {
    if (client->every_frame.load(std::memory_order_relaxed)) return true;
  }
  return false;
}

void LiveServer::Send(int client_id, const Message& message) {
  std::shared_ptr<Client> client;
  {
    std::lock_guard lock(impl_->clients_mutex);
    auto it = impl_->clients.find(client_id);
    if (it == impl_->clients.end()) return;
    client = it->second;
  }
  client->Offer(message);
}

ServerStats LiveServer::Stats() const {
  ServerStats stats;
  stats.connections = impl_->connections.load();
  stats.refused = impl_->refused.load();
  stats.bad_messages = impl_->bad_messages.load();
  stats.write_failures = impl_->write_failures.load();
  std::lock_guard lock(impl_->clients_mutex);
  stats.dropped_total = impl_->dropped_by_gone.load();
  for (const auto& [id, client] : impl_->clients) {
    stats.clients.push_back({id, client->address, client->sent.load(), client->dropped.load()});
    stats.dropped_total += client->dropped.load();
  }
  return stats;
}

std::string QueryValue(std::string_view query, std::string_view key) {
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    const std::size_t eq = pair.find('=');
    if (UrlDecode(pair.substr(0, eq)) == key) {
      return eq == std::string_view::npos ? "" : UrlDecode(pair.substr(eq + 1));
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return "";
}

bool OriginMatchesHost(std::string_view origin, std::string_view host) {
  if (origin.empty()) return true;
  for (std::string_view scheme : {"http://", "https://"}) {
    if (origin.starts_with(scheme)) return !host.empty() && origin.substr(scheme.size()) == host;
  }
  return false;  // "null" (a file or sandboxed page) and anything else
}

std::string SafeRelativePath(std::string_view path) {
  if (path.empty() || path.front() == '/') return "";
  std::string out;
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t slash = std::min(path.find('/', start), path.size());
    const std::string_view part = path.substr(start, slash - start);
    if (part.empty() || part == "." || part == ".." ||
        part.find_first_of(std::string_view("\\\0:", 3)) != std::string_view::npos) {
      return "";
    }
    if (!out.empty()) out += '/';
    out += part;
    start = slash + 1;
  }
  return out;
}

std::string ContentTypeOf(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

}  // namespace mocap::live
