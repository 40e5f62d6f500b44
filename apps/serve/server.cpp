// The HTTP + WebSocket server of `safeteleop serve`: see server.hpp.
#include "server.hpp"

#include <atomic>
#include <chrono>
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
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "safeteleop/core/error.hpp"
#include "web_root.hpp"

namespace safeteleop::serve {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = boost::system::error_code;

namespace {

constexpr std::size_t kMaxClients = 32;
constexpr std::size_t kMaxHeaderBytes = 8192;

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

/// "host:port" / "[v6]:port" / "host" → the host part.
std::string host_part(std::string_view host_header) {
  if (!host_header.empty() && host_header.front() == '[') {
    const std::size_t close = host_header.find(']');
    return std::string(
        host_header.substr(0, close == std::string_view::npos ? host_header.size() : close + 1));
  }
  return std::string(host_header.substr(0, host_header.find(':')));
}

}  // namespace

class WsSession;

struct Server::Impl {
  ServerOptions options;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  WebRoot web_root;
  std::unique_ptr<LiveSim> live;
  std::optional<net::signal_set> signals;
  std::string bound_host;

  std::mutex sessions_mutex;
  std::map<std::uint64_t, std::weak_ptr<WsSession>> sessions;
  std::atomic<std::uint64_t> next_client{1};

  std::atomic<std::uint64_t> http_requests{0}, http_rejected{0}, ws_accepted{0}, ws_closed{0},
      messages_rejected{0}, frames_sent{0}, frames_dropped{0};

  Impl(const ServerOptions& o, const LiveOptions& live_options);
  void do_accept();
  void broadcast(const std::shared_ptr<const std::string>& message, bool droppable);
  void send_to(std::uint64_t client, const std::shared_ptr<const std::string>& message);
  void add(std::uint64_t id, const std::shared_ptr<WsSession>& s);
  void remove(std::uint64_t id);
  std::size_t open_sessions();
  [[nodiscard]] bool host_allowed(std::string_view host_header) const;
  [[nodiscard]] std::string status_json();
};

// ---------------------------------------------------------------------------------------------
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, Server::Impl& server, std::uint64_t id)
      : ws_(std::move(socket)),
        server_(server),
        id_(id),
        peer_(peer_name(beast::get_lowest_layer(ws_).socket())) {}

  void start(http::request<http::empty_body> request) {
    request_ = std::move(request);
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "safeteleop"); }));
    ws_.read_message_max(server_.options.max_message_bytes);
    ws_.async_accept(request_, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  /// Thread-safe: queue `message` for this page.
  void deliver(std::shared_ptr<const std::string> message, bool droppable) {
    net::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message),
                                   droppable]() mutable { self->enqueue(std::move(message), droppable); });
  }

 private:
  struct Item {
    std::shared_ptr<const std::string> message;
    bool droppable = false;
  };

  void on_accept(error_code ec) {
    if (ec) {
      log_line("websocket handshake with " + peer_ + " failed: " + ec.message());
      return;
    }
    ++server_.ws_accepted;
    server_.add(id_, shared_from_this());
    log_line("client " + std::to_string(id_) + " connected from " + peer_);
    enqueue(
        std::make_shared<const std::string>(nlohmann::json{
            {"type", "welcome"}, {"client", id_}, {"max_message_bytes", server_.options.max_message_bytes}}
                                                .dump()),
        false);
    enqueue(server_.live->hello(), false);
    do_read();
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  void reject(const std::string& reason) {
    ++server_.messages_rejected;
    log_line("rejected message from client " + std::to_string(id_) + " (" + peer_ + "): " + reason);
    enqueue(std::make_shared<const std::string>(nlohmann::json{{"type", "error"}, {"reason", reason}}.dump()),
            false);
  }

  void on_read(error_code ec, std::size_t) {
    if (ec) {
      if (ec == websocket::error::message_too_big) {
        ++server_.messages_rejected;
        log_line("rejected message from client " + std::to_string(id_) + " (" + peer_ + "): larger than " +
                 std::to_string(server_.options.max_message_bytes) + " bytes; connection closed (1009)");
      } else if (ec == websocket::error::closed) {
        log_line("client " + std::to_string(id_) + " closed the connection");
      } else {
        log_line("client " + std::to_string(id_) + " gone: " + ec.message());
      }
      closed_ = true;
      queue_.clear();
      ++server_.ws_closed;
      server_.remove(id_);
      server_.live->on_disconnect(id_);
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

  void enqueue(std::shared_ptr<const std::string> message, bool droppable) {
    if (closed_ || !message) return;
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
    queue_.push_back({std::move(message), droppable});
    if (!writing_) do_write();
  }

  void do_write() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(*queue_.front().message),
                    beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }

  void on_write(error_code ec, std::size_t) {
    writing_ = false;
    if (ec) {
      closed_ = true;
      queue_.clear();
      return;  // the read side sees the failure too and cleans up
    }
    if (queue_.front().droppable) ++server_.frames_sent;
    queue_.pop_front();
    if (!queue_.empty()) do_write();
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
      log_line("rejected HTTP request from " + peer_ + ": " + ec.message());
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
      reject(req, http::status::forbidden, "Host '" + std::string(req[http::field::host]) + "' not allowed");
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
      if (server_.open_sessions() >= kMaxClients) {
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
    log_line("rejected HTTP request from " + peer_ + ": " + std::to_string(static_cast<int>(status)) + " " +
             reason);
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
    : options(o), web_root(o.web_root) {
  if (!std::filesystem::exists(web_root.root() / "index.html"))
    throw InvalidArgument("--web-root: no index.html in " + web_root.root().string());
  std::string host = options.host == "localhost" ? "127.0.0.1" : options.host;
  error_code ec;
  const net::ip::address address = net::ip::make_address(host, ec);
  if (ec) throw InvalidArgument("--host: not an IP address: '" + options.host + "'");
  bound_host = host;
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
  if (bound_host == "0.0.0.0" || bound_host == "::") return true;  // the user chose to serve the network
  const std::string host = host_part(host_header);
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" || host == bound_host ||
         host == "[" + bound_host + "]";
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
  impl_->live->start();
  impl_->ioc.run();
  impl_->live->stop();
}

void Server::stop() {
  net::post(impl_->ioc, [this] {
    error_code ignored;
    impl_->acceptor.close(ignored);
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
  return out;
}

LiveStats Server::live_stats() const { return impl_->live->stats(); }

}  // namespace safeteleop::serve
