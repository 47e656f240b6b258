#include "udp_bus.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <string>

namespace ankle::can {
namespace {

// Nodes announce themselves with a 1-byte hello (on open and every second) and frames go
// only to the slots heard from in the last 3 s, so empty slots cost nothing. A node that has
// heard no one yet sends to every slot.
class UdpBusTransport final : public Transport {
 public:
  UdpBusTransport(int fd, in_addr host, int base_port, int slot, std::string uri)
      : fd_(fd), base_port_(base_port), slot_(slot), uri_(std::move(uri)) {
    for (int i = 0; i < kUdpBusSlots; ++i) {
      auto& peer = peers_[static_cast<std::size_t>(i)];
      peer = sockaddr_in{};
      peer.sin_family = AF_INET;
      peer.sin_addr = host;
      peer.sin_port = htons(static_cast<std::uint16_t>(base_port + i));
    }
    hello_all(now());
  }
  ~UdpBusTransport() override { ::close(fd_); }

  std::error_code send(const Frame& frame) noexcept override {
    if (frame.dlc > 8) return TransportError::invalid_frame;
    const double t = now();
    if (t - last_hello_s_ >= kHelloPeriodS) hello_all(t);
    std::array<std::uint8_t, kWireSize> wire{};
    encode_wire(frame, wire);
    bool anyone = false;
    for (int i = 0; i < kUdpBusSlots; ++i)
      anyone = anyone || (i != slot_ && alive(i, t));
    for (int i = 0; i < kUdpBusSlots; ++i) {
      if (i == slot_ || (anyone && !alive(i, t))) continue;
      if (!send_to(i, wire.data(), wire.size())) return {errno, std::generic_category()};
    }
    return {};
  }

  std::error_code receive(Frame& frame, std::chrono::microseconds timeout) noexcept override {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::microseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd p{fd_, POLLIN, 0};
      const int r =
          ::poll(&p, 1, left.count() <= 0 ? 0 : static_cast<int>((left.count() + 999) / 1000));
      if (r == 0) return TransportError::timeout;
      if (r < 0) {
        if (errno == EINTR) continue;
        return {errno, std::generic_category()};
      }
      std::array<std::uint8_t, kWireSize + 1> buffer{};
      sockaddr_in from{};
      socklen_t from_size = sizeof from;
      const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT,
                                   reinterpret_cast<sockaddr*>(&from), &from_size);
      if (n < 0) {
        if (errno == EAGAIN || errno == ECONNREFUSED) continue;
        return {errno, std::generic_category()};
      }
      const int sender = ntohs(from.sin_port) - base_port_;
      const double t = now();
      if (sender >= 0 && sender < kUdpBusSlots && sender != slot_) {
        const bool was_alive = alive(sender, t);
        last_heard_s_[static_cast<std::size_t>(sender)] = t;
        if (n == 1) {  // a hello: answer a newcomer so it learns about this node at once
          if (!was_alive) (void)send_to(sender, &kHello, 1);
          continue;
        }
      }
      if (decode_wire(std::span<const std::uint8_t>(buffer.data(), static_cast<std::size_t>(n)),
                      frame))
        return {};
      return TransportError::invalid_frame;  // a stray datagram: reported, not fatal
    }
  }

  const std::string& uri() const noexcept override { return uri_; }

 private:
  static constexpr double kHelloPeriodS = 1.0;
  static constexpr double kAliveS = 3.0;
  static constexpr std::uint8_t kHello = 'H';

  static double now() noexcept {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  bool alive(int i, double t) const noexcept {
    const double heard = last_heard_s_[static_cast<std::size_t>(i)];
    return heard > 0.0 && t - heard <= kAliveS;
  }
  // An empty slot answers with ICMP port-unreachable, which an unconnected socket ignores.
  bool send_to(int i, const void* data, std::size_t size) noexcept {
    const auto& peer = peers_[static_cast<std::size_t>(i)];
    return ::sendto(fd_, data, size, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&peer),
                    sizeof peer) >= 0 ||
           errno == ECONNREFUSED || errno == EAGAIN;
  }
  void hello_all(double t) noexcept {
    last_hello_s_ = t;
    for (int i = 0; i < kUdpBusSlots; ++i)
      if (i != slot_) (void)send_to(i, &kHello, 1);
  }

  int fd_;
  int base_port_;
  int slot_;
  std::array<sockaddr_in, kUdpBusSlots> peers_{};
  std::array<double, kUdpBusSlots> last_heard_s_{};
  double last_hello_s_ = 0.0;
  std::string uri_;
};

}  // namespace

std::unique_ptr<Transport> open_udp_bus(std::string_view uri, std::string_view host_port) {
  const std::string u(uri);
  const std::size_t colon = host_port.rfind(':');
  if (colon == std::string_view::npos)
    throw TransportOpenError("'" + u + "': expected udp:HOST:PORT");
  const std::string host(host_port.substr(0, colon));
  const std::string_view port_text = host_port.substr(colon + 1);
  int port = 0;
  const auto [end, ec] =
      std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (ec != std::errc{} || end != port_text.data() + port_text.size() || port < 1 ||
      port > 65535 - kUdpBusSlots)
    throw TransportOpenError("'" + u + "': port must be 1.." +
                             std::to_string(65535 - kUdpBusSlots));
  in_addr address{};
  if (::inet_pton(AF_INET, host.c_str(), &address) != 1)
    throw TransportOpenError("'" + u + "': '" + host + "' is not an IPv4 address");
  if ((ntohl(address.s_addr) >> 24) != 127)
    throw TransportOpenError("'" + u + "': the UDP bus stays on loopback (127.0.0.0/8)");

  for (int slot = 0; slot < kUdpBusSlots; ++slot) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw TransportOpenError(u + ": socket: " + std::strerror(errno));
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_addr = address;
    local.sin_port = htons(static_cast<std::uint16_t>(port + slot));
    if (::bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) == 0) {
      const int buffer = 1 << 20;  // room for bursts while a node is busy
      (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
      return std::make_unique<UdpBusTransport>(fd, address, port, slot, u);
    }
    const int err = errno;
    ::close(fd);
    if (err != EADDRINUSE) throw TransportOpenError(u + ": bind: " + std::strerror(err));
  }
  throw TransportOpenError("'" + u + "': all " + std::to_string(kUdpBusSlots) +
                           " node slots of the bus are in use");
}

}  // namespace ankle::can
