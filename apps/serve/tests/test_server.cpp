// The server in-process on a free port, with real sockets: files and traversal attempts over raw HTTP,
// Host / method / header-size checks, the WebSocket stream (hello, state at the assistant rate),
// malformed and oversized messages, abrupt disconnects, a client that never reads, several clients,
// input that flies the vehicle, commands.
#include <sys/socket.h>
#include <sys/time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "safeteleop/core/error.hpp"
#include "server.hpp"

namespace safeteleop::serve {
namespace {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;

void receive_timeout(tcp::socket& socket, int seconds) {
  timeval tv{seconds, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
}

/// Sends `request` verbatim, returns everything the server answers until it closes.
std::string http_raw(unsigned short port, const std::string& request) {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  receive_timeout(socket, 10);
  net::write(socket, net::buffer(request));
  std::string out;
  boost::system::error_code ec;
  char buffer[4096];
  for (;;) {
    const std::size_t n = socket.read_some(net::buffer(buffer), ec);
    if (ec) break;
    out.append(buffer, n);
  }
  return out;
}

std::string get(unsigned short port, const std::string& target, const std::string& host = "127.0.0.1") {
  return http_raw(port, "GET " + target + " HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n");
}

int status_of(const std::string& response) {
  return response.size() > 12 ? std::stoi(response.substr(9, 3)) : 0;
}

struct WsClient {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  explicit WsClient(unsigned short port, int receive_buffer = 0, const std::string& host = "",
                    const std::string& origin = "") {
    if (receive_buffer > 0) {
      ws.next_layer().open(tcp::v4());
      ws.next_layer().set_option(net::socket_base::receive_buffer_size(receive_buffer));
    }
    ws.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    receive_timeout(ws.next_layer(), 10);
    if (!origin.empty()) {
      ws.set_option(websocket::stream_base::decorator(
          [origin](websocket::request_type& req) { req.set(beast::http::field::origin, origin); }));
    }
    ws.handshake(host.empty() ? "127.0.0.1:" + std::to_string(port) : host, "/ws");
  }
  json read() {
    beast::flat_buffer b;
    ws.read(b);
    return json::parse(beast::buffers_to_string(b.data()));
  }
  /// The next message of `type` (skipping others).
  json next(const std::string& type, int max_messages = 400) {
    for (int i = 0; i < max_messages; ++i) {
      json m = read();
      if (m["type"] == type) return m;
    }
    ADD_FAILURE() << "no '" << type << "' message";
    return {};
  }
  void send(const std::string& text) {
    ws.text(true);
    ws.write(net::buffer(text));
  }
};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("safeteleop-server-" + std::to_string(::getpid()));
    fs::remove_all(base_);
    fs::create_directories(base_ / "web");
    std::ofstream(base_ / "web" / "index.html") << "<!doctype html>index";
    std::ofstream(base_ / "secret.txt") << "TOP-SECRET";
    fs::create_symlink(base_ / "secret.txt", base_ / "web" / "leak.txt");
    ServerOptions options;
    options.port = 0;
    options.web_root = base_ / "web";
    options.socket_send_buffer = 8192;  // so that a client that does not read fills it within a second
    LiveOptions live;
    live.scenario_path = std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/default.yaml";
    live.out_dir = (base_ / "runs").string();
    server_ = std::make_unique<Server>(options, live);
    port_ = server_->port();
    thread_ = std::thread([this] { server_->run(); });
  }
  void TearDown() override {
    server_->stop();
    thread_.join();
    server_.reset();
    fs::remove_all(base_);
  }

  fs::path base_;
  std::unique_ptr<Server> server_;
  unsigned short port_ = 0;
  std::thread thread_;
};

TEST_F(ServerTest, ServesTheWebRootAndNothingOutsideIt) {
  const std::string index = get(port_, "/");
  EXPECT_EQ(status_of(index), 200);
  EXPECT_NE(index.find("index"), std::string::npos);
  EXPECT_NE(index.find("Content-Type: text/html"), std::string::npos);
  for (const std::string target :
       {"/../secret.txt", "/..%2fsecret.txt", "/%2e%2e/secret.txt", "/%2E%2e/secret.txt", "/leak.txt",
        "/web/../../secret.txt", "/.%2e/.%2e/secret.txt"}) {
    const std::string r = get(port_, target);
    EXPECT_TRUE(status_of(r) == 403 || status_of(r) == 400) << target << " -> " << r.substr(0, 40);
    EXPECT_EQ(r.find("TOP-SECRET"), std::string::npos) << target;
  }
  const std::string absolute = get(port_, (base_ / "secret.txt").string());
  EXPECT_EQ(status_of(absolute), 404);
  EXPECT_EQ(absolute.find("TOP-SECRET"), std::string::npos);
  EXPECT_EQ(status_of(get(port_, "/etc/passwd")), 404);
  EXPECT_EQ(status_of(get(port_, "/a%00b")), 400);
  EXPECT_EQ(status_of(get(port_, "/%zz")), 400);
  EXPECT_GE(server_->stats().http_rejected, 10u);
}

TEST_F(ServerTest, RejectsOtherMethodsHostsAndOversizedRequests) {
  EXPECT_EQ(
      status_of(http_raw(
          port_, "POST / HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")),
      405);
  EXPECT_EQ(status_of(http_raw(port_, "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 5\r\n\r\nhello")),
            400);
  EXPECT_EQ(status_of(get(port_, "/", "evil.example:8080")), 403);  // DNS rebinding
  const std::string huge =
      "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: " + std::string(20000, 'a') + "\r\n\r\n";
  EXPECT_EQ(status_of(http_raw(port_, huge)), 431);
  EXPECT_EQ(status_of(http_raw(port_, "NONSENSE\r\n\r\n")), 400);
  // A cross-site page may not open the WebSocket.
  const std::string cross =
      "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: "
      "Upgrade\r\nSec-WebSocket-Key: "
      "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nOrigin: http://evil.example\r\n\r\n";
  EXPECT_EQ(status_of(http_raw(port_, cross)), 403);
  // The server still serves.
  EXPECT_EQ(status_of(get(port_, "/")), 200);
}

TEST_F(ServerTest, LogAndSummaryInTheFormatOfRun) {
  WsClient c(port_);
  (void)c.next("state");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::string log = get(port_, "/api/log.csv");
  EXPECT_EQ(status_of(log), 200);
  EXPECT_NE(log.find("\r\n\r\nt,px,py,pz,vx,vy,vz,ahx,ahy,ahz,ax,ay,az,status,cycle_us,clearance,clearance_"
                     "min,active\n"),
            std::string::npos);
  const std::string summary = get(port_, "/api/summary.json");
  const json s = json::parse(summary.substr(summary.find("\r\n\r\n") + 4));
  EXPECT_EQ(s["scenario"], "default");
  EXPECT_GT(s["steps"].get<int>(), 3);
}

TEST_F(ServerTest, StreamsStateAtTheAssistantRate) {
  WsClient c(port_);
  const json welcome = c.read();
  EXPECT_EQ(welcome["type"], "welcome");
  const json hello = c.next("hello");
  EXPECT_EQ(hello["scenario"]["file"], "default");
  EXPECT_EQ(hello["obstacles"].size(), 3u);
  const json first = c.next("state");
  json last;
  for (int i = 0; i < 30; ++i) last = c.next("state");
  const double dt = last["t"].get<double>() - first["t"].get<double>();
  EXPECT_NEAR(dt, 30.0 / 30.0, 0.05);  // 30 frames = 30 cycles of 1/30 s
  for (const char* key : {"p", "v", "a_operator", "a_assisted", "a_corrective", "status", "hud_status",
                          "clearance", "speed", "cycle_us", "planes", "plan", "reach", "rpi"}) {
    EXPECT_TRUE(last.contains(key)) << key;
  }
}

TEST_F(ServerTest, MalformedMessagesAreAnsweredAndTheConnectionStays) {
  WsClient c(port_);
  (void)c.next("state");
  for (const std::string bad : {"{", "[]", R"({"type":"input","h":[9,0,0],"seq":1})", R"({"type":"warp"})",
                                R"({"type":"load","scenario":"../../etc/passwd"})"}) {
    c.send(bad);
    const json e = c.next("error");
    EXPECT_FALSE(e["reason"].get<std::string>().empty()) << bad;
  }
  c.ws.binary(true);
  c.ws.write(net::buffer(std::string("\x01\x02", 2)));
  EXPECT_EQ(c.next("error")["reason"], "binary frame (text JSON expected)");
  c.send(R"({"type":"load","scenario":"no-such-scenario"})");
  EXPECT_NE(c.next("error")["reason"].get<std::string>().find("no shipped scenario"), std::string::npos);
  (void)c.next("state");  // still streaming
  EXPECT_GE(server_->stats().messages_rejected, 6u);
}

TEST_F(ServerTest, OversizedMessageClosesOnlyThatConnection) {
  WsClient big(port_), other(port_);
  (void)big.next("state");
  (void)other.next("state");
  bool closed = false;
  try {
    big.send(R"({"type":"reset","pad":")" + std::string(100000, 'x') + "\"}");
  } catch (const boost::system::system_error&) {
    closed = true;  // the server closed while the client was still writing (EPIPE / reset)
  }
  try {
    for (int i = 0; i < 400 && !closed; ++i) (void)big.read();
  } catch (const boost::system::system_error& e) {
    closed = true;
    EXPECT_EQ(big.ws.reason().code, websocket::close_code::too_big) << e.what();
    EXPECT_NE(std::string(big.ws.reason().reason.c_str()).find("message too big"), std::string::npos)
        << "the 1009 close carries a reason";
  }
  EXPECT_TRUE(closed);
  const double t0 = other.next("state")["t"].get<double>();
  const double t1 = [&] {
    json s;
    for (int i = 0; i < 10; ++i) s = other.next("state");
    return s["t"].get<double>();
  }();
  EXPECT_GT(t1, t0);
  EXPECT_GE(server_->stats().messages_rejected, 1u);
}

TEST_F(ServerTest, SurvivesAbruptDisconnectsAndClientsThatNeverRead) {
  {
    WsClient gone(port_);
    (void)gone.next("state");
    gone.ws.next_layer().close();  // no close handshake
  }
  WsClient slow(port_, 4096);  // connected, never reads again
  WsClient watcher(port_);
  const auto wall0 = std::chrono::steady_clock::now();
  const double t0 = watcher.next("state")["t"].get<double>();
  json s;
  for (int i = 0; i < 60; ++i) s = watcher.next("state");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double sim = s["t"].get<double>() - t0;
  EXPECT_NEAR(sim, 2.0, 0.1);   // 60 cycles
  EXPECT_NEAR(wall, sim, 0.5);  // in real time, not held up by the slow client
  const ServerStats stats = server_->stats();
  EXPECT_GE(stats.ws_closed, 1u);
  EXPECT_EQ(stats.ws_open, 2u);
  // The slow client's socket is full: its queue is capped, the oldest frames were dropped.
  EXPECT_GT(stats.frames_dropped, 0u);
  std::cerr << "frames dropped for the slow client: " << stats.frames_dropped << '\n';
}

TEST_F(ServerTest, InputFliesTheVehicleAndAGoneClientLetsGo) {
  WsClient pilot(port_), watcher(port_);
  const json start = watcher.next("state");
  const double z0 = start["p"][2].get<double>();
  for (int i = 0; i < 10; ++i) {
    pilot.send(R"({"type":"input","h":[0,0,1],"seq":)" + std::to_string(i + 1) + "}");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // The watcher's frames are queued in order: read on to the first frame flown with the last input.
  json s;
  for (int i = 0; i < 400; ++i) {
    s = watcher.next("state");
    if (s["input_seq"] == 10) break;
  }
  EXPECT_EQ(s["input_seq"], 10);
  EXPECT_GT(s["p"][2].get<double>(), z0 + 0.1);
  EXPECT_GT(s["a_operator"][2].get<double>(), 0.0);
  pilot.ws.next_layer().close();  // the pilot vanishes with the stick held
  bool let_go = false;
  for (int i = 0; i < 400 && !let_go; ++i) {
    s = watcher.next("state");
    let_go = s["handle"][2].get<double>() == 0.0;  // its input no longer counts
  }
  EXPECT_TRUE(let_go);
  EXPECT_LT(s["a_operator"][2].get<double>(), 0.0);  // velocity mapping: back to rest
}

TEST_F(ServerTest, CommandsSwitchMethodPauseLoadAndSave) {
  WsClient c(port_);
  (void)c.next("state");
  c.send(R"({"type":"method","method":"svm"})");
  EXPECT_EQ(c.next("hello")["method"], "svm");
  EXPECT_EQ(c.next("state")["method"], "svm");
  c.send(R"({"type":"pause","paused":true})");
  (void)c.next("hello");
  const double t_paused = c.next("state")["t"].get<double>();
  EXPECT_EQ(c.next("state")["t"].get<double>(), t_paused);
  c.send(R"({"type":"pause","paused":false})");
  c.send(R"({"type":"save"})");
  const json saved = c.next("saved");
  const fs::path dir = saved["dir"].get<std::string>();
  EXPECT_TRUE(fs::exists(dir / "log.csv"));
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
  EXPECT_TRUE(fs::exists(dir / "flight.mcap"));
  EXPECT_GT(fs::file_size(dir / "flight.mcap"), 100U);
  c.send(R"({"type":"load","scenario":"ch4-fig4.4-side-obstacles"})");
  EXPECT_EQ(c.next("hello")["scenario"]["file"], "ch4-fig4.4-side-obstacles");
  c.send(R"({"type":"reset"})");
  (void)c.next("hello");
  EXPECT_LT(c.next("state")["t"].get<double>(), 0.2);
}

// ---- issue 17: the edges a new user hits -------------------------------------------------------

/// A server with chosen options and scenario directory, started and stopped by the test.
struct Running {
  std::unique_ptr<Server> server;
  std::thread thread;
  unsigned short port = 0;
  Running(ServerOptions options, LiveOptions live) {
    options.port = 0;
    server = std::make_unique<Server>(options, live);
    port = server->port();
    thread = std::thread([this] { server->run(); });
  }
  ~Running() {
    server->stop();
    thread.join();
  }
};

class ServerEdgeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("safeteleop-server-edge-" + std::to_string(::getpid()));
    fs::remove_all(base_);
    fs::create_directories(base_ / "web");
    fs::create_directories(base_ / "scenarios");
    std::ofstream(base_ / "web" / "index.html") << "<!doctype html>index";
    fs::copy_file(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/default.yaml",
                  base_ / "scenarios" / "default.yaml");
    options_.web_root = base_ / "web";
    live_.scenario_path = (base_ / "scenarios" / "default.yaml").string();
    live_.out_dir = (base_ / "runs").string();
  }
  void TearDown() override { fs::remove_all(base_); }
  fs::path base_;
  ServerOptions options_;
  LiveOptions live_;
};

bool handshake_refused(unsigned short port, const std::string& host = "", const std::string& origin = "") {
  try {
    WsClient c(port, 0, host, origin);
    return false;
  } catch (const boost::system::system_error&) {
    return true;
  }
}

TEST(HostCheck, AWildcardBindKeepsAnExplicitAllowList) {
  // 0.0.0.0 is never bound in a test (loopback only): the allow-list it gets is checked as a function.
  const std::vector<std::string> names =
      allowed_host_names("0.0.0.0", {"192.168.1.5", "MyHost"}, {"pilot.lan:8080"});
  for (const char* ok : {"127.0.0.1:8080", "localhost", "[::1]:9000", "0.0.0.0:8080", "192.168.1.5:8080",
                         "myhost", "PILOT.LAN:8080"}) {
    EXPECT_TRUE(host_header_allowed(names, ok)) << ok;
  }
  // DNS rebinding: the attacker's name resolves to this machine; Host (and Origin) carry that name.
  for (const char* bad : {"evil.example:8080", "evil.example", "", "192.168.1.6", "pilot.lan.evil.example"}) {
    EXPECT_FALSE(host_header_allowed(names, bad)) << bad;
  }
  // A loopback bind does not take the interface names.
  EXPECT_FALSE(host_header_allowed(allowed_host_names("127.0.0.1", {"192.168.1.5"}, {}), "192.168.1.5"));
  EXPECT_THROW((void)allowed_host_names("0.0.0.0", {}, {":8080"}), InvalidArgument);
  EXPECT_TRUE(exposed_address("0.0.0.0"));
  EXPECT_TRUE(exposed_address("::"));
  EXPECT_TRUE(exposed_address("192.168.1.5"));
  EXPECT_FALSE(exposed_address("127.0.0.1"));
  EXPECT_FALSE(exposed_address("localhost"));
  EXPECT_FALSE(exposed_address("::1"));
}

TEST_F(ServerEdgeTest, HostAndOriginMustBeOnTheAllowList) {
  options_.allowed_hosts = {"pilot.lan"};
  Running r(options_, live_);
  EXPECT_FALSE(r.server->exposed());
  const std::string port = std::to_string(r.port);
  EXPECT_EQ(status_of(get(r.port, "/", "127.0.0.1:" + port)), 200);
  EXPECT_EQ(status_of(get(r.port, "/", "localhost:" + port)), 200);
  EXPECT_EQ(status_of(get(r.port, "/", "pilot.lan:" + port)), 200);
  EXPECT_EQ(status_of(get(r.port, "/", "PILOT.lan:" + port)), 200);
  EXPECT_EQ(status_of(get(r.port, "/", "evil.example:" + port)), 403);
  EXPECT_TRUE(handshake_refused(r.port, "evil.example:" + port, "http://evil.example:" + port));
  EXPECT_TRUE(handshake_refused(r.port, "127.0.0.1:" + port, "http://evil.example:" + port));
  EXPECT_FALSE(handshake_refused(r.port, "pilot.lan:" + port, "http://pilot.lan:" + port));
  const auto names = r.server->allowed_hosts();
  EXPECT_NE(std::find(names.begin(), names.end(), "pilot.lan"), names.end());
}

TEST_F(ServerEdgeTest, IdleClientsDoNotLockThePilotOut) {
  options_.max_clients = 4;
  options_.evict_after_s = 0.5;
  Running r(options_, live_);
  std::vector<std::unique_ptr<WsClient>> idle;
  for (int i = 0; i < 4; ++i) idle.push_back(std::make_unique<WsClient>(r.port));
  // Right away the server is full: nobody has been silent long enough to give way.
  EXPECT_TRUE(handshake_refused(r.port));
  std::this_thread::sleep_for(std::chrono::milliseconds(900));
  WsClient pilot(r.port);
  EXPECT_EQ(pilot.next("hello")["type"], "hello");
  pilot.send(R"({"type":"input","h":[1,0,0],"seq":1})");
  (void)pilot.next("state");
  EXPECT_GE(r.server->stats().ws_evicted, 1u);
  // The page silent longest (the first) was told why.
  bool told = false;
  try {
    for (int i = 0; i < 600; ++i) (void)idle.front()->read();
  } catch (const boost::system::system_error&) {
    told = std::string(idle.front()->ws.reason().reason.c_str()).find("idle") != std::string::npos;
  }
  EXPECT_TRUE(told);
}

TEST_F(ServerEdgeTest, APageSilentForTheIdleTimeoutIsClosed) {
  options_.idle_timeout_s = 1.0;
  Running r(options_, live_);
  WsClient c(r.port);
  const auto t0 = std::chrono::steady_clock::now();
  bool closed = false;
  try {
    for (int i = 0; i < 400; ++i) (void)c.read();
  } catch (const boost::system::system_error&) {
    closed = true;
  }
  const double after = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(closed);
  EXPECT_LT(after, 5.0);
  EXPECT_NE(std::string(c.ws.reason().reason.c_str()).find("idle"), std::string::npos);
}

TEST_F(ServerEdgeTest, RejectionsAreLoggedAtALimitedRate) {
  options_.log_rate_per_s = 5.0;
  options_.log_burst = 10.0;
  Running r(options_, live_);
  WsClient c(r.port);
  (void)c.next("state");
  testing::internal::CaptureStderr();
  for (int i = 0; i < 1000; ++i) c.send("{");
  const auto t0 = std::chrono::steady_clock::now();
  while (r.server->stats().messages_rejected < 1000 &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string err = testing::internal::GetCapturedStderr();
  std::size_t lines = 0;
  for (std::size_t at = err.find("rejected message"); at != std::string::npos;
       at = err.find("rejected message", at + 1))
    ++lines;
  EXPECT_EQ(r.server->stats().messages_rejected, 1000u);
  EXPECT_LE(static_cast<double>(lines), 10.0 + 5.0 * (elapsed + 1.0) + 1.0)
      << lines << " lines in " << elapsed << " s";
  EXPECT_GE(r.server->stats().log_suppressed, 900u);
  // The client still flies.
  c.send(R"({"type":"input","h":[0,0,1],"seq":1})");
  (void)c.next("state", 5000);
}

TEST_F(ServerEdgeTest, ABadScenarioBesideTheServedOneNeitherAbortsNorLeaks) {
  std::ofstream(base_ / "secret.txt") << "TOP-SECRET first bytes of a system file";
  fs::create_symlink(base_ / "secret.txt", base_ / "scenarios" / "leak.yaml");
  {
    std::ifstream in(base_ / "scenarios" / "default.yaml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t at = text.find("name: ", text.find("obstacles:"));
    ASSERT_NE(at, std::string::npos);
    text.insert(at + 6, "\xff\xfe");
    std::ofstream(base_ / "scenarios" / "latin1.yaml") << text;
  }
  Running r(options_, live_);
  WsClient c(r.port);
  const json hello = c.next("hello");
  EXPECT_EQ(hello["scenarios"].size(), 3u);
  for (const char* name : {"latin1", "leak"}) {
    c.send(std::string(R"({"type":"load","scenario":")") + name + "\"}");
    const std::string reason = c.next("error")["reason"].get<std::string>();
    EXPECT_NE(reason.find("not a valid scenario"), std::string::npos) << reason;
    EXPECT_EQ(reason.find("TOP-SECRET"), std::string::npos) << reason;
  }
  // Still the served flight, still streaming.
  const json s = c.next("state");
  EXPECT_GT(s["t"].get<double>(), 0.0);
  c.send(R"({"type":"reset"})");
  EXPECT_EQ(c.next("hello")["scenario"]["file"], "default");
}

TEST_F(ServerEdgeTest, HudSaysCorrectingOnlyWhenTheCommandChanges) {
  Running r(options_, live_);
  WsClient c(r.port);
  // default.yaml at rest between its walls, no stick: the walls only touch the reachable set and the
  // end wall is far (the assistant is inactive, issue 13), the command stays zero: the HUD must never
  // say CORRECTING.
  int hud_correcting = 0;
  for (int i = 0; i < 60; ++i) {
    const json s = c.next("state");
    const double ac = std::hypot(s["a_corrective"][0].get<double>(), s["a_corrective"][1].get<double>(),
                                 s["a_corrective"][2].get<double>());
    if (s["hud_status"] == "correcting") {
      ++hud_correcting;
      EXPECT_GT(ac, 0.02) << s.dump();
    }
  }
  EXPECT_EQ(hud_correcting, 0);
}

}  // namespace
}  // namespace safeteleop::serve
