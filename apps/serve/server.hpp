#pragma once
// The HTTP + WebSocket server of `safeteleop serve` (Boost.Beast, header-only, Debian's 1.74).
//
//   GET /, /main.js, ...      files of the web root (web_root.hpp: never outside it)
//   GET /api/log.csv          the live flight's log since the last reset (io::log_csv, as `run`)
//   GET /api/summary.json     its summary (io::summary_to_json, as `run`)
//   GET /api/status           server counters (JSON): clients, frames dropped, messages rejected, ...
//   GET /ws (Upgrade)         the WebSocket of protocol.hpp: hello + 30 Hz state frames out,
//                             stick input and commands in
// Threads: the network runs on the thread that calls run() (one io_context); the simulation on its
// own thread (live_sim.hpp), which hands every frame over with a post() and never waits on a
// socket. Each page has a send queue of at most ServerOptions::max_queued_frames state frames:
// when a page reads too slowly the oldest queued frame is dropped (counted), control messages are
// never dropped.
// Robustness: requests are GET/HEAD only, headers <= 8 KiB, no body; a WebSocket message larger than
// max_message_bytes closes that connection (status 1009, "message too big"), a malformed one is
// answered with {"type":"error","reason":...}; every rejection is logged with its reason on stderr.
// Host and Origin are checked (a page of another site cannot drive the vehicle through the user's
// browser, nor can a rebound DNS name), also on a wildcard bind: the Host must be one of
// allowed_hosts() (loopback names, the bound address, on 0.0.0.0 / :: this machine's interface
// addresses and host name, plus ServerOptions::allowed_hosts). A client that vanishes only ends its
// own session. A page that has sent nothing for idle_timeout_s is closed (1001 "idle"); when all
// max_clients slots are taken, a new page takes the slot of the page silent longest if that one has
// been silent for at least evict_after_s. Rejections are logged at most log_burst lines at once and
// log_rate_per_s lines per second on average; the rest are counted and summarised in the next line.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "live_sim.hpp"

namespace safeteleop::serve {

struct ServerOptions {
  std::string host = "127.0.0.1";  ///< IPv4/IPv6 address to bind ("localhost" = 127.0.0.1)
  unsigned short port = 8080;      ///< 0 = any free port (see Server::port())
  std::filesystem::path web_root;  ///< directory of index.html (must exist)
  std::size_t max_queued_frames = 8;
  std::size_t max_message_bytes = kMaxClientMessageBytes;
  bool handle_signals = false;  ///< SIGINT / SIGTERM stop run() (the CLI)
  bool log_requests = false;    ///< one stderr line per HTTP request
  int socket_send_buffer = 0;   ///< SO_SNDBUF of accepted sockets [bytes]; 0 = the system's (tests: small)
  std::vector<std::string> allowed_hosts;  ///< extra Host names a page may use (--allow-host), no port
  std::size_t max_clients = 32;            ///< WebSocket clients at once
  double idle_timeout_s = 600.0;  ///< a page that sent nothing for this long is closed [s]; 0 = never
  double evict_after_s = 10.0;    ///< when full, a page silent this long gives its slot to a new one [s]
  double log_rate_per_s = 5.0;    ///< rejection log lines per second on average
  double log_burst = 20.0;        ///< rejection log lines at once
  /// --foxglove: the live Foxglove view at ws://HOST:PORT/foxglove (docs/serve.md): Foxglove's WebSocket
  /// protocol (subprotocol foxglove.websocket.v1), read-only: channels /safeteleop/state (the page's state
  /// frame, JSON) and /safeteleop/scene (foxglove.SceneUpdate); no message of such a client can change the
  /// flight, so its Origin (Foxglove's app) is not checked; the Host check applies as for pages.
  bool foxglove = false;
};

struct ServerStats {
  std::uint64_t http_requests = 0;
  std::uint64_t http_rejected = 0;  ///< 4xx answers
  std::uint64_t ws_accepted = 0;
  std::uint64_t ws_open = 0;
  std::uint64_t ws_closed = 0;
  std::uint64_t messages_rejected = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;
  std::uint64_t ws_evicted = 0;      ///< closed for being idle (timeout or a new page in a full server)
  std::uint64_t log_suppressed = 0;  ///< rejection log lines not printed (rate limit)
};

/// The Host names (host part, lower case, IPv6 in brackets) pages may use for a server bound to
/// `bind_address`: 127.0.0.1, localhost, [::1], the bound address; for 0.0.0.0 / :: also
/// `interface_names` (this machine's addresses and host name); plus `extra` (--allow-host; a port is
/// ignored). Throws InvalidArgument for an empty extra name.
[[nodiscard]] std::vector<std::string> allowed_host_names(const std::string& bind_address,
                                                          const std::vector<std::string>& interface_names,
                                                          const std::vector<std::string>& extra);
/// True when the Host header (name[:port]) names one of `allowed` (case-insensitive).
[[nodiscard]] bool host_header_allowed(const std::vector<std::string>& allowed, std::string_view host_header);
/// True when `bind_address` is not a loopback address (0.0.0.0, ::, a LAN address).
[[nodiscard]] bool exposed_address(const std::string& bind_address);
/// This machine's interface addresses (as Host names) and host name.
[[nodiscard]] std::vector<std::string> local_host_names();

class Server {
 public:
  /// Loads the scenario, checks the web root and binds (throws InvalidArgument naming --host,
  /// --port, --web-root or the scenario key on failure). Nothing runs until run().
  Server(const ServerOptions& options, const LiveOptions& live);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  [[nodiscard]] unsigned short port() const noexcept;
  /// Starts the simulation and serves until stop() (or a signal with handle_signals).
  void run();
  /// Thread-safe; run() returns soon after.
  void stop();
  [[nodiscard]] ServerStats stats() const;
  [[nodiscard]] LiveStats live_stats() const;
  /// The Host names (without port) a request may carry, e.g. "127.0.0.1", "localhost", "[::1]".
  [[nodiscard]] std::vector<std::string> allowed_hosts() const;
  /// True when bound to an address other than loopback (the CLI warns).
  [[nodiscard]] bool exposed() const;

  struct Impl;  ///< internal (server.cpp): the sessions hold a reference to it

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::serve
