#include "safeteleop/bridge/udp.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>

#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {
sockaddr_in to_sockaddr(const Endpoint& e) noexcept {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(e.port);
  a.sin_addr.s_addr = htonl(e.address);
  return a;
}
}  // namespace

Endpoint Endpoint::parse(std::string_view text, std::string_view field) {
  const auto fail = [&](const std::string& what) -> Endpoint {
    throw InvalidArgument(std::string(field) + ": " + what + " (got '" + std::string(text) + "')");
  };
  const std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == text.size())
    return fail("must be HOST:PORT, e.g. 127.0.0.1:14540");
  unsigned port = 0;
  const std::string_view port_text = text.substr(colon + 1);
  const auto r = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (r.ec != std::errc() || r.ptr != port_text.data() + port_text.size() || port > 65535)
    return fail("port must be an integer in [0, 65535]");
  const std::string host(text.substr(0, colon));
  Endpoint e;
  e.port = static_cast<std::uint16_t>(port);
  in_addr addr{};
  if (inet_pton(AF_INET, host.c_str(), &addr) == 1) {
    e.address = ntohl(addr.s_addr);
    return e;
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || found == nullptr)
    return fail("host '" + host + "' is not an IPv4 address and does not resolve");
  e.address = ntohl(reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr.s_addr);
  freeaddrinfo(found);
  return e;
}

std::string Endpoint::to_string() const {
  return std::to_string((address >> 24) & 0xFF) + "." + std::to_string((address >> 16) & 0xFF) + "." +
         std::to_string((address >> 8) & 0xFF) + "." + std::to_string(address & 0xFF) + ":" +
         std::to_string(port);
}

UdpSocket::UdpSocket(const Endpoint& local, std::string_view field) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(std::string(field) + ": socket(): " + std::strerror(errno));
  const sockaddr_in a = to_sockaddr(local);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(std::string(field) + ": cannot bind " + local.to_string() + ": " +
                             std::strerror(err));
  }
  sockaddr_in bound{};
  socklen_t size = sizeof(bound);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &size);
  local_.address = ntohl(bound.sin_addr.s_addr);
  local_.port = ntohs(bound.sin_port);
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}
UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_), local_(other.local_) { other.fd_ = -1; }
UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    local_ = other.local_;
    other.fd_ = -1;
  }
  return *this;
}

std::size_t UdpSocket::receive(std::span<std::uint8_t> buffer, Endpoint& from) noexcept {
  sockaddr_in a{};
  socklen_t size = sizeof(a);
  const ssize_t n =
      ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&a), &size);
  if (n <= 0) return 0;
  from.address = ntohl(a.sin_addr.s_addr);
  from.port = ntohs(a.sin_port);
  return static_cast<std::size_t>(n);
}

bool UdpSocket::send(std::span<const std::uint8_t> bytes, const Endpoint& to) noexcept {
  if (!to.valid()) return false;
  const sockaddr_in a = to_sockaddr(to);
  const ssize_t n = ::sendto(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT,
                             reinterpret_cast<const sockaddr*>(&a), sizeof(a));
  return n == static_cast<ssize_t>(bytes.size());
}

bool UdpSocket::wait_readable(std::int64_t timeout_us) const noexcept {
  pollfd p{fd_, POLLIN, 0};
  const int ms = timeout_us <= 0 ? 0 : static_cast<int>((timeout_us + 999) / 1000);
  return ::poll(&p, 1, ms) > 0;
}

}  // namespace safeteleop::bridge
