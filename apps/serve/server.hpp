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
// browser, nor can a rebound DNS name). A client that vanishes only ends its own session.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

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
};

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

  struct Impl;  ///< internal (server.cpp): the sessions hold a reference to it

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::serve
