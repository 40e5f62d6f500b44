// The HTTP + WebSocket server of `safeteleop serve`: see server.hpp.
#include "server.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <utility>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <ifaddrs.h>
#include <net/if.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <set>

#include "safeteleop/core/error.hpp"
#include "safeteleop/report/mcap_log.hpp"
#include "web_root.hpp"

namespace safeteleop::serve {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = boost::system::error_code;

namespace {

constexpr std::size_t kMaxHeaderBytes = 8192;
constexpr std::size_t kMaxQueuedErrors = 16;  // error replies queued for one page; beyond, not sent

std::mutex log_mutex;
void log_line(const std::string& line) {
  std::lock_guard lock(log_mutex);
  std::cerr << "[serve] " << line << '\n';
}

std::string peer_name(const tcp::socket& socket) {
  error_code ec;
  const tcp::endpoint ep = socket.remote_endpoint(ec);
  if (ec) return "?";
  std::ostringstream s;
  s << ep;
  return s.str();
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// "host:port" / "[v6]:port" / "host" → the host part, lower case.
std::string host_part(std::string_view host_header) {
  if (!host_header.empty() && host_header.front() == '[') {
    const std::size_t close = host_header.find(']');
    return lower(
        std::string(host_header.substr(0, close == std::string_view::npos ? host_header.size() : close + 1)));
  }
  return lower(std::string(host_header.substr(0, host_header.find(':'))));
}

}  // namespace

std::vector<std::string> local_host_names() {
  std::vector<std::string> names;
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) == 0) {
    for (const ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
      if (i->ifa_addr == nullptr || (i->ifa_flags & IFF_UP) == 0) continue;
      if (i->ifa_addr->sa_family == AF_INET) {
        const auto* in = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
        net::ip::address_v4::bytes_type b;
        std::memcpy(b.data(), &in->sin_addr, 4);
        names.push_back(net::ip::address_v4(b).to_string());
      } else if (i->ifa_addr->sa_family == AF_INET6) {
        const auto* in6 = reinterpret_cast<const sockaddr_in6*>(i->ifa_addr);
        net::ip::address_v6::bytes_type b;
        std::memcpy(b.data(), &in6->sin6_addr, 16);
        const net::ip::address_v6 v6(b);
        if (!v6.is_link_local()) names.push_back("[" + v6.to_string() + "]");
      }
    }
    ::freeifaddrs(list);
  }
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) == 0 && host[0] != '\0') names.push_back(lower(host));
  return names;
}

std::vector<std::string> allowed_host_names(const std::string& bind_address,
                                            const std::vector<std::string>& interface_names,
                                            const std::vector<std::string>& extra) {
  std::set<std::string> allowed = {"127.0.0.1", "localhost", "[::1]"};
  error_code ec;
  const net::ip::address address =
      net::ip::make_address(bind_address == "localhost" ? std::string("127.0.0.1") : bind_address, ec);
  if (!ec) {
    allowed.insert(lower(address.is_v6() ? "[" + address.to_string() + "]" : address.to_string()));
    if (address.is_unspecified()) {
      for (const std::string& name : interface_names) allowed.insert(host_part(name));
    }
  }
  for (const std::string& name : extra) {
    const std::string h = host_part(name);
    if (h.empty()) throw InvalidArgument("--allow-host: empty host name");
    allowed.insert(h);
  }
  return {allowed.begin(), allowed.end()};
}

bool host_header_allowed(const std::vector<std::string>& allowed, std::string_view host_header) {
  const std::string host = host_part(host_header);
  return !host.empty() && std::find(allowed.begin(), allowed.end(), host) != allowed.end();
}

bool exposed_address(const std::string& bind_address) {
  error_code ec;
  const net::ip::address a =
      net::ip::make_address(bind_address == "localhost" ? std::string("127.0.0.1") : bind_address, ec);
  return ec || !a.is_loopback();
}

namespace {

/// Rejection log lines: a token bucket (burst, rate per second); suppressed lines are counted and
/// the next printed line says how many were left out.
class RateLimitedLog {
 public:
  RateLimitedLog(double rate_per_s, double burst) : rate_(rate_per_s), burst_(burst), tokens_(burst) {}
  void line(const std::string& text) {
    std::string prefix;
    {
      std::lock_guard lock(mutex_);
      const auto now = std::chrono::steady_clock::now();
      if (started_)
        tokens_ = std::min(burst_, tokens_ + rate_ * std::chrono::duration<double>(now - last_).count());
      started_ = true;
      last_ = now;
      if (tokens_ < 1.0) {
        ++pending_;
        ++suppressed_total_;
        return;
      }
      tokens_ -= 1.0;
      if (pending_ > 0) prefix = "(" + std::to_string(pending_) + " similar lines not logged) ";
      pending_ = 0;
    }
    log_line(prefix + text);
  }
  [[nodiscard]] std::uint64_t suppressed() const {
    std::lock_guard lock(mutex_);
    return suppressed_total_;
  }

 private:
  mutable std::mutex mutex_;
  double rate_, burst_, tokens_;
  bool started_ = false;
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t pending_ = 0, suppressed_total_ = 0;
};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

class WsSession;
constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

struct Server::Impl {
  ServerOptions options;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  WebRoot web_root;
  std::unique_ptr<LiveSim> live;
  std::optional<net::signal_set> signals;
  std::vector<std::string> allowed;  // Host names (host_part form)
  RateLimitedLog rejections;
  net::steady_timer sweep{ioc};

  std::mutex sessions_mutex;
  std::map<std::uint64_t, std::weak_ptr<WsSession>> sessions;
  std::atomic<std::uint64_t> next_client{1};

  std::atomic<std::uint64_t> http_requests{0}, http_rejected{0}, ws_accepted{0}, ws_closed{0},
      messages_rejected{0}, frames_sent{0}, frames_dropped{0}, ws_evicted{0};

  Impl(const ServerOptions& o, const LiveOptions& live_options);
  void do_accept();
  void broadcast(const std::shared_ptr<const std::string>& message, bool droppable);
  void send_to(std::uint64_t client, const std::shared_ptr<const std::string>& message);
  void add(std::uint64_t id, const std::shared_ptr<WsSession>& s);
  void remove(std::uint64_t id);
  std::size_t open_sessions();
  /// Full server: closes the page silent longest if silent >= evict_after_s; true if a slot is free.
  bool evict_for_new_client();
  void sweep_idle();
  [[nodiscard]] bool host_allowed(std::string_view host_header) const;
  [[nodiscard]] std::string status_json();
};

// ---------------------------------------------------------------------------------------------
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, Server::Impl& server, std::uint64_t id, bool foxglove = false)
      : ws_(std::move(socket)),
        server_(server),
        id_(id),
        peer_(peer_name(beast::get_lowest_layer(ws_).socket())),
        last_received_ns_(now_ns()),
        foxglove_(foxglove) {}

  /// Seconds since this page last sent a message (or connected).
  [[nodiscard]] double silent_s(std::int64_t now) const {
    if (foxglove_) return 0.0;  // a viewer sends nothing after subscribing: never idle, never evicted
    return static_cast<double>(now - last_received_ns_.load()) * 1e-9;
  }
  [[nodiscard]] std::uint64_t id() const noexcept { return id_; }

  /// Thread-safe: close this page with `code` and `reason` (idle timeout, eviction).
  void close_from_server(websocket::close_code code, std::string reason) {
    net::post(ws_.get_executor(), [self = shared_from_this(), code, reason = std::move(reason)] {
      self->close_with(code, reason);
    });
  }

  void start(http::request<http::empty_body> request) {
    request_ = std::move(request);
    beast::get_lowest_layer(ws_).expires_never();
    // Pings every 15 s; a peer that answers nothing for 30 s is gone (the page's browser answers).
    websocket::stream_base::timeout timeouts =
        websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.idle_timeout = std::chrono::seconds(30);
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    ws_.set_option(websocket::stream_base::decorator([foxglove = foxglove_](websocket::response_type& res) {
      res.set(http::field::server, "safeteleop");
      if (foxglove) res.set(http::field::sec_websocket_protocol, kFoxgloveSubprotocol);
    }));
    ws_.read_message_max(0);  // the limit is ours (on_read), so that the close carries a reason
    ws_.async_accept(request_, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  /// Thread-safe: queue `message` for this page.
  void deliver(std::shared_ptr<const std::string> message, bool droppable) {
    net::post(ws_.get_executor(),
              [self = shared_from_this(), message = std::move(message), droppable]() mutable {
                if (self->foxglove_) {
                  self->foxglove_deliver(*message, droppable);
                } else {
                  self->enqueue(std::move(message), droppable);
                }
              });
  }

 private:
  struct Item {
    std::shared_ptr<const std::string> message;
    bool droppable = false;
    bool error = false;
    bool binary = false;  // Foxglove message frames
  };

  // ---- the Foxglove WebSocket protocol (foxglove.websocket.v1), read-only ----
  static constexpr std::uint32_t kFoxgloveStateChannel = 1, kFoxgloveSceneChannel = 2;

  void foxglove_start() {
    const nlohmann::json info = {{"op", "serverInfo"},
                                 {"name", "safeteleop serve"},
                                 {"capabilities", nlohmann::json::array()},
                                 {"supportedEncodings", nlohmann::json::array()},
                                 {"metadata", nlohmann::json::object()},
                                 {"sessionId", std::to_string(id_)}};
    enqueue(std::make_shared<const std::string>(info.dump()), false);
    const nlohmann::json state_schema = {{"title", "safeteleop.Frame"},
                                         {"type", "object"},
                                         {"description", "the page's state frame (docs/serve.md)"}};
    const nlohmann::json advertise = {
        {"op", "advertise"},
        {"channels", nlohmann::json::array({{{"id", kFoxgloveStateChannel},
                                             {"topic", "/safeteleop/state"},
                                             {"encoding", "json"},
                                             {"schemaName", "safeteleop.Frame"},
                                             {"schema", state_schema.dump()},
                                             {"schemaEncoding", "jsonschema"}},
                                            {{"id", kFoxgloveSceneChannel},
                                             {"topic", "/safeteleop/scene"},
                                             {"encoding", "json"},
                                             {"schemaName", "foxglove.SceneUpdate"},
                                             {"schema", report::FoxgloveScene::schema()},
                                             {"schemaEncoding", "jsonschema"}}})}};
    enqueue(std::make_shared<const std::string>(advertise.dump()), false);
    foxglove_scene_from(*server_.live->hello());
  }

  /// The obstacles of a hello message, for the scene channel (rebuilt when the page loads another scenario).
  void foxglove_scene_from(const std::string& hello) {
    const nlohmann::json j = nlohmann::json::parse(hello, nullptr, false);
    if (!j.is_object() || j.value("type", "") != "hello") return;
    std::vector<geometry::Polytope> obstacles;
    std::vector<std::string> names;
    for (const auto& o : j.value("obstacles", nlohmann::json::array())) {
      std::vector<Vec3> vertices;
      for (const auto& v : o["vertices"])
        vertices.emplace_back(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
      try {
        obstacles.push_back(geometry::Polytope::from_vertices(std::span<const Vec3>(vertices)));
        names.push_back(o.value("name", "obstacle"));
      } catch (const std::exception&) {  // the live flight built it from the same vertices: not expected
      }
    }
    foxglove_scene_.emplace(obstacles, names, j.value("radius", 0.3));
  }

  void foxglove_deliver(const std::string& message, bool droppable) {
    if (!droppable) {  // control messages of pages; a new hello means another scenario
      foxglove_scene_from(message);
      return;
    }
    if (foxglove_subscriptions_.empty()) return;
    const nlohmann::json frame = nlohmann::json::parse(message, nullptr, false);
    if (!frame.is_object() || frame.value("type", "") != "state") return;
    const auto timestamp = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                          std::chrono::system_clock::now().time_since_epoch())
                                                          .count());
    std::string scene;
    for (const auto& [subscription, channel] : foxglove_subscriptions_) {
      std::string payload;
      if (channel == kFoxgloveStateChannel) {
        payload = message;
      } else {
        if (scene.empty() && foxglove_scene_) {
          const auto vec = [](const nlohmann::json& v) {
            return Vec3(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
          };
          std::vector<Vec3> offsets;
          for (const auto& o : frame.value("obstacle_offsets", nlohmann::json::array()))
            offsets.push_back(vec(o));
          const std::string status = frame.value("status", "inactive");
          const bool acting = status != "inactive" && status != "limited" && status != "monitoring" &&
                              status != "invalid_input";
          report::SceneSets sets;  // the frame's sets (live_sim.cpp): plan, planes {a, b}, reach / rpi {c, L}
          for (const auto& q : frame.value("plan", nlohmann::json::array())) sets.plan.push_back(vec(q));
          for (const auto& pl : frame.value("planes", nlohmann::json::array()))
            sets.planes.emplace_back(vec(pl["a"]).normalized(), pl["b"].get<double>());
          const auto ellipsoids = [&](const char* key, std::vector<std::pair<Vec3, Mat3>>& into) {
            for (const auto& e : frame.value(key, nlohmann::json::array())) {
              Mat3 L;
              for (int i = 0; i < 9; ++i) L(i / 3, i % 3) = e["L"][static_cast<std::size_t>(i)].get<double>();
              into.emplace_back(vec(e["c"]), L * L.transpose());  // E(c, Q), Q = L Lᵀ
            }
          };
          ellipsoids("reach", sets.reach);
          ellipsoids("rpi", sets.tube);
          scene = foxglove_scene_->update(frame.value("t", 0.0), vec(frame["p"]), acting, offsets, &sets);
        }
        payload = scene;
      }
      std::string data;  // opcode 0x01 | u32 subscription id | u64 timestamp ns | payload (little endian)
      data.reserve(13 + payload.size());
      data.push_back('\x01');
      for (int k = 0; k < 4; ++k) data.push_back(static_cast<char>((subscription >> (8 * k)) & 0xFF));
      for (int k = 0; k < 8; ++k) data.push_back(static_cast<char>((timestamp >> (8 * k)) & 0xFF));
      data += payload;
      enqueue(std::make_shared<const std::string>(std::move(data)), true, false, true);
    }
  }

  /// {"op":"subscribe","subscriptions":[{"id","channelId"}]} / {"op":"unsubscribe","subscriptionIds":[...]}.
  void foxglove_read(const std::string& text) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    const std::string op = j.is_object() ? j.value("op", "") : "";
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const auto& sub : j["subscriptions"]) {
        if (!sub.is_object() || !sub.contains("id") || !sub.contains("channelId") ||
            !sub["id"].is_number_unsigned() || !sub["channelId"].is_number_unsigned()) {
          reject("foxglove subscribe: each subscription needs an unsigned id and channelId");
          continue;
        }
        const auto channel = sub["channelId"].get<std::uint32_t>();
        if (channel != kFoxgloveStateChannel && channel != kFoxgloveSceneChannel) {
          reject("foxglove subscribe: no channel " + std::to_string(channel));
          continue;
        }
        if (foxglove_subscriptions_.size() < 16)
          foxglove_subscriptions_[sub["id"].get<std::uint32_t>()] = channel;
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
      for (const auto& id : j["subscriptionIds"]) {
        if (id.is_number_unsigned()) foxglove_subscriptions_.erase(id.get<std::uint32_t>());
      }
    } else {
      reject("foxglove: this server is read-only (subscribe / unsubscribe only)");
    }
  }

  void on_accept(error_code ec) {
    if (ec) {
      log_line("websocket handshake with " + peer_ + " failed: " + ec.message());
      return;
    }
    ++server_.ws_accepted;
    server_.add(id_, shared_from_this());
    log_line("client " + std::to_string(id_) + (foxglove_ ? " (Foxglove viewer)" : "") + " connected from " +
             peer_);
    if (foxglove_) {
      foxglove_start();
      do_read();
      return;
    }
    enqueue(
        std::make_shared<const std::string>(nlohmann::json{
            {"type", "welcome"}, {"client", id_}, {"max_message_bytes", server_.options.max_message_bytes}}
                                                .dump()),
        false);
    enqueue(server_.live->hello(), false);
    do_read();
  }

  void do_read() {
    // At most max_message_bytes + 1 bytes of one message are ever buffered.
    const std::size_t limit =
        server_.options.max_message_bytes + 1 - std::min(buffer_.size(), server_.options.max_message_bytes);
    ws_.async_read_some(buffer_, limit, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  void reject(const std::string& reason) {
    ++server_.messages_rejected;
    server_.rejections.line("rejected message from client " + std::to_string(id_) + " (" + peer_ +
                            "): " + reason);
    if (queued_errors_ >= kMaxQueuedErrors)
      return;  // a page that floods and never reads gets no more replies
    ++queued_errors_;
    const nlohmann::json error = foxglove_
                                     ? nlohmann::json{{"op", "status"}, {"level", 2}, {"message", reason}}
                                     : nlohmann::json{{"type", "error"}, {"reason", reason}};
    enqueue(std::make_shared<const std::string>(
                error.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)),
            false, true);
  }

  void close_with(websocket::close_code code, const std::string& reason) {
    if (closing_ || finished_) return;
    closing_ = true;
    closed_ = true;
    queue_.erase(queue_.begin() + (writing_ ? 1 : 0), queue_.end());
    ws_.async_close(websocket::close_reason(code, reason), [self = shared_from_this(), reason](error_code) {
      self->finish("closed by the server: " + reason);
    });
  }

  /// Once per session: the slot, the pilot's input and the counters.
  void finish(const std::string& why) {
    if (finished_) return;
    finished_ = true;
    closed_ = true;
    log_line("client " + std::to_string(id_) + " " + why);
    ++server_.ws_closed;
    server_.remove(id_);
    server_.live->on_disconnect(id_);
  }

  void on_read(error_code ec, std::size_t) {
    if (ec) {
      queue_.erase(queue_.begin() + (writing_ ? 1 : 0), queue_.end());
      if (finished_) return;
      if (closing_) return;  // close_with's handler finishes
      finish(ec == websocket::error::closed ? std::string("closed the connection") : "gone: " + ec.message());
      return;
    }
    last_received_ns_ = now_ns();
    if (buffer_.size() > server_.options.max_message_bytes) {
      ++server_.messages_rejected;
      server_.rejections.line("rejected message from client " + std::to_string(id_) + " (" + peer_ +
                              "): larger than " + std::to_string(server_.options.max_message_bytes) +
                              " bytes; connection closed (1009)");
      buffer_.consume(buffer_.size());
      close_with(
          websocket::close_code::too_big,
          "message too big (more than " + std::to_string(server_.options.max_message_bytes) + " bytes)");
      return;
    }
    if (!ws_.is_message_done()) {
      do_read();
      return;
    }
    if (!ws_.got_text()) {
      buffer_.consume(buffer_.size());
      reject("binary frame (text JSON expected)");
      do_read();
      return;
    }
    const std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (foxglove_) {
      foxglove_read(text);
      do_read();
      return;
    }
    ClientMessage message;
    std::string error;
    if (!parse_client_message(text, message, error)) {
      reject(error);
    } else if (message.type == ClientMessage::Type::input) {
      server_.live->on_input(id_, message);
    } else {
      server_.live->on_command(id_, message);
    }
    do_read();
  }

  void enqueue(std::shared_ptr<const std::string> message, bool droppable, bool error = false,
               bool binary = false) {
    if (closed_ || !message) {
      if (error) --queued_errors_;
      return;
    }
    if (droppable) {
      // The frame being written (front, while writing_) stays; beyond the limit the oldest queued
      // state frame goes.
      std::size_t queued = 0;
      for (std::size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) queued += queue_[i].droppable ? 1 : 0;
      if (queued >= server_.options.max_queued_frames) {
        for (std::size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) {
          if (queue_[i].droppable) {
            queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
            ++server_.frames_dropped;
            break;
          }
        }
      }
    }
    queue_.push_back({std::move(message), droppable, error, binary});
    if (!writing_) do_write();
  }

  void do_write() {
    writing_ = true;
    ws_.text(!queue_.front().binary);
    ws_.async_write(net::buffer(*queue_.front().message),
                    beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }

  void on_write(error_code ec, std::size_t) {
    writing_ = false;
    if (!queue_.empty() && queue_.front().error) --queued_errors_;
    if (ec) {
      closed_ = true;
      queue_.clear();
      return;  // the read side sees the failure too and cleans up
    }
    if (queue_.empty()) return;
    if (queue_.front().droppable) ++server_.frames_sent;
    queue_.pop_front();
    if (!queue_.empty() && !closed_) do_write();
  }

  websocket::stream<beast::tcp_stream> ws_;
  Server::Impl& server_;
  std::uint64_t id_;
  std::string peer_;
  http::request<http::empty_body> request_;
  beast::flat_buffer buffer_;
  std::deque<Item> queue_;
  bool writing_ = false;
  bool closed_ = false;
  bool finished_ = false;
  bool closing_ = false;  // close_with() started the close handshake
  std::size_t queued_errors_ = 0;
  std::atomic<std::int64_t> last_received_ns_;
  bool foxglove_ = false;
  std::map<std::uint32_t, std::uint32_t> foxglove_subscriptions_;  // subscription id -> channel
  std::optional<report::FoxgloveScene> foxglove_scene_;
};

// ---------------------------------------------------------------------------------------------
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, Server::Impl& server)
      : stream_(std::move(socket)), server_(server), peer_(peer_name(stream_.socket())) {}

  void run() {
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
  }

 private:
  void do_read() {
    parser_.emplace();
    parser_->header_limit(kMaxHeaderBytes);
    parser_->body_limit(0);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream || ec == net::error::eof || ec == beast::error::timeout ||
        ec == net::error::connection_reset || ec == net::error::operation_aborted) {
      error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    if (ec) {
      ++server_.http_rejected;
      server_.rejections.line("rejected HTTP request from " + peer_ + ": " + ec.message());
      respond_error(ec == http::error::header_limit ? http::status::request_header_fields_too_large
                                                    : http::status::bad_request,
                    11, "bad request: " + ec.message(), true);
      return;
    }
    ++server_.http_requests;
    http::request<http::empty_body> req = parser_->release();
    const std::string target(req.target());
    if (server_.options.log_requests)
      log_line(std::string(req.method_string()) + " " + target + " from " + peer_);
    if (!server_.host_allowed(req[http::field::host])) {
      reject(req, http::status::forbidden,
             "Host '" + std::string(req[http::field::host]).substr(0, 64) +
                 "' not allowed (--allow-host adds a name)");
      return;
    }
    if (websocket::is_upgrade(req) && target == "/foxglove" && server_.options.foxglove) {
      // Read-only viewer (Foxglove, Lichtblick): any Origin, its subprotocol required.
      const std::string protocols(req[http::field::sec_websocket_protocol]);
      if (protocols.find(kFoxgloveSubprotocol) == std::string::npos) {
        reject(req, http::status::bad_request,
               std::string("/foxglove needs the subprotocol ") + kFoxgloveSubprotocol);
        return;
      }
      if (server_.open_sessions() >= server_.options.max_clients && !server_.evict_for_new_client()) {
        reject(req, http::status::service_unavailable, "too many clients");
        return;
      }
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), server_, server_.next_client++, true)
          ->start(std::move(req));
      return;
    }
    if (websocket::is_upgrade(req)) {
      if (target != "/ws") {
        reject(req, http::status::not_found, "WebSocket upgrade on " + target.substr(0, 64));
        return;
      }
      const std::string origin(req[http::field::origin]);
      const std::string expected = "http://" + std::string(req[http::field::host]);
      if (!origin.empty() && origin != expected) {
        reject(req, http::status::forbidden, "WebSocket from origin '" + origin.substr(0, 64) + "'");
        return;
      }
      if (server_.open_sessions() >= server_.options.max_clients && !server_.evict_for_new_client()) {
        reject(req, http::status::service_unavailable, "too many clients");
        return;
      }
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), server_, server_.next_client++)
          ->start(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      reject(req, http::status::method_not_allowed,
             std::string(req.method_string()) + " " + target.substr(0, 64));
      return;
    }
    const std::string path = target.substr(0, target.find_first_of("?#"));
    if (path == "/api/log.csv") {
      send_body(req, server_.live->log_csv(), "text/csv; charset=utf-8", "log.csv");
    } else if (path == "/api/summary.json") {
      send_body(req, server_.live->summary_json(), "application/json", "summary.json");
    } else if (path == "/api/status") {
      send_body(req, server_.status_json(), "application/json", "");
    } else {
      const Resolved r = server_.web_root.resolve(target);
      if (r.status != ResolveStatus::ok) {
        const http::status status = r.status == ResolveStatus::bad_request ? http::status::bad_request
                                    : r.status == ResolveStatus::forbidden ? http::status::forbidden
                                                                           : http::status::not_found;
        reject(req, status, target.substr(0, 128) + ": " + r.reason);
        return;
      }
      std::ifstream in(r.file, std::ios::binary);
      std::ostringstream body;
      body << in.rdbuf();
      send_body(req, body.str(), std::string(content_type(r.file)), "");
    }
  }

  void reject(const http::request<http::empty_body>& req, http::status status, const std::string& reason) {
    ++server_.http_rejected;
    server_.rejections.line("rejected HTTP request from " + peer_ + ": " +
                            std::to_string(static_cast<int>(status)) + " " + reason);
    // A rejected request ends its connection.
    respond_error(status, req.version(), std::string(http::obsolete_reason(status)) + "\n", true);
  }

  void respond_error(http::status status, unsigned version, std::string body, bool close) {
    auto res = std::make_shared<http::response<http::string_body>>(status, version == 11 ? 11 : version);
    res->set(http::field::server, "safeteleop");
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->keep_alive(!close);
    res->body() = std::move(body);
    res->prepare_payload();
    write(res);
  }

  void send_body(const http::request<http::empty_body>& req, std::string body, const std::string& type,
                 const std::string& download_name) {
    auto res = std::make_shared<http::response<http::string_body>>(http::status::ok, req.version());
    res->set(http::field::server, "safeteleop");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    res->set("X-Frame-Options", "DENY");
    if (!download_name.empty())
      res->set(http::field::content_disposition, "attachment; filename=" + download_name);
    res->keep_alive(req.keep_alive());
    const std::size_t size = body.size();
    if (req.method() != http::verb::head) res->body() = std::move(body);
    res->prepare_payload();
    if (req.method() == http::verb::head) res->content_length(size);
    write(res);
  }

  void write(const std::shared_ptr<http::response<http::string_body>>& res) {
    res_ = res;
    http::async_write(stream_, *res, [self = shared_from_this(), res](error_code ec, std::size_t) {
      if (ec || !res->keep_alive()) {
        error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->res_.reset();
      self->do_read();
    });
  }

  beast::tcp_stream stream_;
  Server::Impl& server_;
  std::string peer_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> res_;
};

// ---------------------------------------------------------------------------------------------
Server::Impl::Impl(const ServerOptions& o, const LiveOptions& live_options)
    : options(o), web_root(o.web_root), rejections(o.log_rate_per_s, o.log_burst) {
  if (!std::filesystem::exists(web_root.root() / "index.html"))
    throw InvalidArgument("--web-root: no index.html in " + web_root.root().string());
  std::string host = options.host == "localhost" ? "127.0.0.1" : options.host;
  error_code ec;
  const net::ip::address address = net::ip::make_address(host, ec);
  if (ec) throw InvalidArgument("--host: not an IP address: '" + options.host + "'");
  allowed =
      allowed_host_names(host, address.is_unspecified() ? local_host_names() : std::vector<std::string>{},
                         options.allowed_hosts);
  live = std::make_unique<LiveSim>(
      live_options, [this](std::shared_ptr<const std::string> m, bool droppable) { broadcast(m, droppable); },
      [this](std::uint64_t client, std::shared_ptr<const std::string> m) { send_to(client, m); });
  const tcp::endpoint endpoint(address, options.port);
  acceptor.open(endpoint.protocol(), ec);
  if (!ec) acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor.bind(endpoint, ec);
  if (!ec) acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    throw InvalidArgument("--port: cannot listen on " + options.host + ":" + std::to_string(options.port) +
                          ": " + ec.message());
  }
}

void Server::Impl::do_accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted) return;
      log_line("accept failed: " + ec.message());
    } else {
      error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);  // small frames go out at once
      if (options.socket_send_buffer > 0)
        socket.set_option(net::socket_base::send_buffer_size(options.socket_send_buffer), ignored);
      std::make_shared<HttpSession>(std::move(socket), *this)->run();
    }
    if (acceptor.is_open()) do_accept();
  });
}

void Server::Impl::broadcast(const std::shared_ptr<const std::string>& message, bool droppable) {
  std::lock_guard lock(sessions_mutex);
  for (auto& [id, weak] : sessions) {
    if (auto s = weak.lock()) s->deliver(message, droppable);
  }
}

void Server::Impl::send_to(std::uint64_t client, const std::shared_ptr<const std::string>& message) {
  std::lock_guard lock(sessions_mutex);
  const auto it = sessions.find(client);
  if (it == sessions.end()) return;
  if (auto s = it->second.lock()) s->deliver(message, false);
}

void Server::Impl::add(std::uint64_t id, const std::shared_ptr<WsSession>& s) {
  std::lock_guard lock(sessions_mutex);
  sessions[id] = s;
}

void Server::Impl::remove(std::uint64_t id) {
  std::lock_guard lock(sessions_mutex);
  sessions.erase(id);
}

std::size_t Server::Impl::open_sessions() {
  std::lock_guard lock(sessions_mutex);
  return sessions.size();
}

bool Server::Impl::host_allowed(std::string_view host_header) const {
  // Also on a wildcard bind: a rebound DNS name (Host and Origin both foreign) is refused.
  return host_header_allowed(allowed, host_header);
}

bool Server::Impl::evict_for_new_client() {
  std::shared_ptr<WsSession> victim;
  double silent = -1.0;
  {
    std::lock_guard lock(sessions_mutex);
    const std::int64_t now = now_ns();
    for (auto& [id, weak] : sessions) {
      if (auto s = weak.lock()) {
        const double q = s->silent_s(now);
        if (q > silent) {
          silent = q;
          victim = s;
        }
      }
    }
    if (!victim || silent < options.evict_after_s) return false;
    sessions.erase(victim->id());
  }
  ++ws_evicted;
  char text[32];
  std::snprintf(text, sizeof text, "%.0f", silent);
  victim->close_from_server(websocket::close_code::going_away,
                            std::string("idle: replaced by a new page after ") + text + " s without input");
  return true;
}

void Server::Impl::sweep_idle() {
  sweep.expires_after(std::chrono::seconds(1));
  sweep.async_wait([this](error_code ec) {
    if (ec) return;
    if (options.idle_timeout_s > 0.0) {
      std::vector<std::shared_ptr<WsSession>> idle;
      {
        std::lock_guard lock(sessions_mutex);
        const std::int64_t now = now_ns();
        for (auto it = sessions.begin(); it != sessions.end();) {
          auto s = it->second.lock();
          if (s && s->silent_s(now) >= options.idle_timeout_s) {
            idle.push_back(s);
            it = sessions.erase(it);
          } else {
            ++it;
          }
        }
      }
      for (const auto& s : idle) {
        ++ws_evicted;
        char text[32];
        std::snprintf(text, sizeof text, "%.0f", options.idle_timeout_s);
        s->close_from_server(websocket::close_code::going_away,
                             std::string("idle: no input for ") + text + " s (reload the page)");
      }
    }
    sweep_idle();
  });
}

std::string Server::Impl::status_json() {
  const LiveStats l = live->stats();
  nlohmann::json j{{"http_requests", http_requests.load()},
                   {"http_rejected", http_rejected.load()},
                   {"ws_accepted", ws_accepted.load()},
                   {"ws_open", open_sessions()},
                   {"ws_closed", ws_closed.load()},
                   {"messages_rejected", messages_rejected.load()},
                   {"frames_sent", frames_sent.load()},
                   {"frames_dropped", frames_dropped.load()},
                   {"ws_evicted", ws_evicted.load()},
                   {"log_suppressed", rejections.suppressed()},
                   {"cycles", l.cycles},
                   {"overruns", l.overruns},
                   {"commands", l.commands}};
  return j.dump();
}

// ---------------------------------------------------------------------------------------------
Server::Server(const ServerOptions& options, const LiveOptions& live)
    : impl_(std::make_unique<Impl>(options, live)) {}

Server::~Server() {
  impl_->live->stop();
  impl_->ioc.stop();
}

unsigned short Server::port() const noexcept {
  error_code ec;
  const tcp::endpoint ep = impl_->acceptor.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void Server::run() {
  if (impl_->options.handle_signals) {
    impl_->signals.emplace(impl_->ioc, SIGINT, SIGTERM);
    impl_->signals->async_wait([this](error_code ec, int) {
      if (!ec) {
        log_line("stopping");
        stop();
      }
    });
  }
  impl_->do_accept();
  impl_->sweep_idle();
  impl_->live->start();
  impl_->ioc.run();
  impl_->live->stop();
}

void Server::stop() {
  net::post(impl_->ioc, [this] {
    error_code ignored;
    impl_->acceptor.close(ignored);
    impl_->sweep.cancel();
    impl_->ioc.stop();
  });
}

ServerStats Server::stats() const {
  const Impl& s = *impl_;
  ServerStats out;
  out.http_requests = s.http_requests.load();
  out.http_rejected = s.http_rejected.load();
  out.ws_accepted = s.ws_accepted.load();
  out.ws_open = impl_->open_sessions();
  out.ws_closed = s.ws_closed.load();
  out.messages_rejected = s.messages_rejected.load();
  out.frames_sent = s.frames_sent.load();
  out.frames_dropped = s.frames_dropped.load();
  out.ws_evicted = s.ws_evicted.load();
  out.log_suppressed = s.rejections.suppressed();
  return out;
}

std::vector<std::string> Server::allowed_hosts() const { return impl_->allowed; }

bool Server::exposed() const { return exposed_address(impl_->options.host); }

LiveStats Server::live_stats() const { return impl_->live->stats(); }

}  // namespace safeteleop::serve
