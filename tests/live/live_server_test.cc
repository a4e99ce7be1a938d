#include "mocap/live/live_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace mocap::live {
namespace {

namespace fs = std::filesystem;

TEST(LiveServerTextTest, QueryValue) {
  EXPECT_EQ(QueryValue("a=1&token=abc%20d&b", "token"), "abc d");
  EXPECT_EQ(QueryValue("token", "token"), "");
  EXPECT_EQ(QueryValue("", "token"), "");
  EXPECT_EQ(QueryValue("tok=1", "token"), "");
  EXPECT_EQ(QueryValue("x=%zz%4", "x"), "%zz%4");  // bad escapes kept as they are
}

TEST(LiveServerTextTest, OriginMustBeThisServer) {
  EXPECT_TRUE(OriginMatchesHost("", "127.0.0.1:8080"));  // not a browser
  EXPECT_TRUE(OriginMatchesHost("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginMatchesHost("http://evil.example", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginMatchesHost("http://127.0.0.1:8081", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginMatchesHost("null", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginMatchesHost("http://127.0.0.1:8080", ""));
}

TEST(LiveServerTextTest, SafeRelativePathStaysInside) {
  EXPECT_EQ(SafeRelativePath("main.js"), "main.js");
  EXPECT_EQ(SafeRelativePath("view/scene.js"), "view/scene.js");
  for (const char* bad :
       {"", "/etc/passwd", "../x", "a/../../x", "a//b", "./a", "a\\b", "c:x", "a/"}) {
    EXPECT_EQ(SafeRelativePath(bad), "") << bad;
  }
  EXPECT_EQ(SafeRelativePath(std::string_view("a\0b", 3)), "");
  EXPECT_EQ(ContentTypeOf("x/main.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeOf("a.bin"), "application/octet-stream");
}

// A page folder and a stand-in three.js, enough for the server to start.
LiveServerOptions TestOptions(const std::string& name) {
  const fs::path root = fs::path(::testing::TempDir()) / name;
  fs::create_directories(root / "web");
  fs::create_directories(root / "vendor/three/build");
  std::ofstream(root / "web/index.html") << "<html>console</html>";
  std::ofstream(root / "vendor/three/build/three.module.js") << "export {};";
  LiveServerOptions options;
  options.port = 0;
  options.web_dir = root / "web";
  options.vendor_dir = root / "vendor";
  return options;
}

// A plain socket speaking just enough HTTP for the handshake: an
// independent client, not civetweb's own.
class RawClient {
 public:
  explicit RawClient(int port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
  }
  ~RawClient() { close(fd_); }
  bool connected() const { return connected_; }
  // The status line of the answer to a request for `path`.
  std::string Request(const std::string& path, const std::string& extra_headers, int port) {
    const std::string request = "GET " + path +
                                " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) + "\r\n" +
                                extra_headers + "\r\n";
    if (send(fd_, request.data(), request.size(), 0) < 0) return "";
    std::string answer;
    char buffer[512];
    while (answer.find("\r\n") == std::string::npos) {
      const ssize_t n = recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      answer.append(buffer, static_cast<std::size_t>(n));
    }
    return answer.substr(0, answer.find("\r\n"));
  }
  std::string Upgrade(const std::string& path, const std::string& origin, int port) {
    return Request(path,
                   "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                   "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
                       (origin.empty() ? "" : "Origin: " + origin + "\r\n"),
                   port);
  }

 private:
  int fd_;
  bool connected_ = false;
};

bool WaitFor(const std::function<bool()>& done) {
  for (int i = 0; i < 3000 && !done(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

TEST(LiveServerTest, ServesThePageAndRefusesOtherOrigins) {
  std::atomic<int> connected{0};
  LiveServerHandlers handlers;
  handlers.connected = [&](int) { ++connected; };
  auto server = LiveServer::Start(TestOptions("server_origin"), handlers);
  ASSERT_TRUE(server.ok()) << server.status();
  const int port = (*server)->port();
  ASSERT_GT(port, 0);
  EXPECT_EQ(RawClient(port).Request("/", "", port), "HTTP/1.1 200 OK");
  EXPECT_EQ(RawClient(port).Request("/app/../../etc/passwd", "", port).substr(9, 3), "404");
  EXPECT_EQ(RawClient(port).Upgrade("/ws", "http://evil.example", port).substr(9, 3), "403");
  EXPECT_EQ(connected.load(), 0);
  RawClient good(port);
  EXPECT_EQ(good.Upgrade("/ws", "http://127.0.0.1:" + std::to_string(port), port).substr(9, 3),
            "101");
  EXPECT_TRUE(WaitFor([&] { return connected.load() == 1; }));
  EXPECT_EQ((*server)->Stats().refused, 1);
}

TEST(LiveServerTest, TokenNeededBeyondLoopback) {
  LiveServerOptions options = TestOptions("server_token");
  options.listen_address = "0.0.0.0";
  EXPECT_FALSE(ValidateLiveServerOptions(options).ok());  // no token: refused to start
  LiveServerOptions typo = options;
  typo.listen_address = "999.1.1.1";  // civetweb would listen everywhere
  typo.token = "t";
  EXPECT_FALSE(ValidateLiveServerOptions(typo).ok());
  options.token = "s3cret";
  auto server = LiveServer::Start(options, {});
  ASSERT_TRUE(server.ok()) << server.status();
  const int port = (*server)->port();
  EXPECT_EQ(RawClient(port).Request("/", "", port).substr(9, 3), "403");
  EXPECT_EQ(RawClient(port).Request("/?token=wrong", "", port).substr(9, 3), "403");
  EXPECT_EQ(RawClient(port).Request("/?token=s3cret", "", port).substr(9, 3), "200");
  EXPECT_EQ(RawClient(port).Upgrade("/ws", "", port).substr(9, 3), "403");
  EXPECT_EQ(RawClient(port).Upgrade("/ws?token=s3cret", "", port).substr(9, 3), "101");
  EXPECT_NE((*server)->Url().find("?token=s3cret"), std::string::npos);
}

TEST(LiveServerTest, AClientThatStopsReadingLosesMessagesAlone) {
  std::atomic<int> connected{0};
  LiveServerHandlers handlers;
  handlers.connected = [&](int) { ++connected; };
  LiveServerOptions options = TestOptions("server_stall");
  options.client_queue_messages = 16;
  auto server = LiveServer::Start(options, handlers);
  ASSERT_TRUE(server.ok());
  const int port = (*server)->port();
  RawClient stalled(port);  // completes the handshake, then never reads
  ASSERT_EQ(stalled.Upgrade("/ws", "", port).substr(9, 3), "101");
  ASSERT_TRUE(WaitFor([&] { return connected.load() == 1; }));
  const auto big = std::make_shared<const std::string>(std::string(256 * 1024, 'x'));
  constexpr int kMessages = 400;  // 100 MB: far beyond any socket buffer
  for (int i = 0; i < kMessages; ++i) (*server)->Broadcast(big);  // must return every time
  const ServerStats stats = (*server)->Stats();
  ASSERT_EQ(stats.clients.size(), 1u);
  EXPECT_GT(stats.clients[0].dropped, kMessages / 2);
  EXPECT_LE(stats.clients[0].sent + stats.clients[0].dropped, kMessages);
}

TEST(LiveServerTest, RefusesWithoutThePage) {
  LiveServerOptions options = TestOptions("server_nopage");
  options.web_dir = "/nonexistent";
  auto server = LiveServer::Start(options, {});
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.status().message().find("/nonexistent"), std::string::npos);
}

}  // namespace
}  // namespace mocap::live
