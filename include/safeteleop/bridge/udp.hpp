#pragma once
// UDP over IPv4 for the links (POSIX sockets). Setup (Endpoint::parse, UdpSocket's constructor) throws
// InvalidArgument / std::runtime_error naming the field and the address; receive() and send() never block,
// never throw and never allocate (the bridge's cycle calls them).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace safeteleop::bridge {

/// An IPv4 address and port (host byte order).
struct Endpoint {
  std::uint32_t address = 0;  ///< e.g. 0x7F000001 = 127.0.0.1
  std::uint16_t port = 0;
  /// "HOST:PORT" with HOST a dotted quad or a name (resolved once, here); throws InvalidArgument naming
  /// `field`.
  static Endpoint parse(std::string_view text, std::string_view field);
  [[nodiscard]] std::string to_string() const;
  [[nodiscard]] bool valid() const noexcept { return port != 0; }
  friend bool operator==(const Endpoint&, const Endpoint&) = default;
};

class UdpSocket {
 public:
  /// Binds a non-blocking socket to `local` (port 0: any free port); throws std::runtime_error naming `field`
  /// and the address when the bind fails (e.g. the port is taken).
  UdpSocket(const Endpoint& local, std::string_view field);
  ~UdpSocket();
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// One datagram into `buffer` (bytes received, 0 when none is waiting; a datagram longer than the buffer is
  /// cut and counted as truncated by the caller's parser). `from` is its sender.
  std::size_t receive(std::span<std::uint8_t> buffer, Endpoint& from) noexcept;
  /// Sends one datagram; false when the kernel refused it (counted by the caller, never retried).
  bool send(std::span<const std::uint8_t> bytes, const Endpoint& to) noexcept;
  /// Waits until a datagram is waiting or `timeout_us` passed (the loop's idle wait; the only blocking call).
  bool wait_readable(std::int64_t timeout_us) const noexcept;
  [[nodiscard]] Endpoint local() const noexcept { return local_; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  int fd_ = -1;
  Endpoint local_;
};

}  // namespace safeteleop::bridge
