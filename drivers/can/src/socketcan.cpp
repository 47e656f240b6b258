#include "ankle/can/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "ankle/can/little_endian.hpp"

namespace ankle::can {
namespace {

using Clock = std::chrono::steady_clock;

class SocketCanTransport final : public Transport {
 public:
  SocketCanTransport(int fd, std::string uri) : fd_(fd), uri_(std::move(uri)) {}
  ~SocketCanTransport() override { ::close(fd_); }

  std::error_code send(const Frame& frame) noexcept override {
    if (frame.dlc > 8) return TransportError::invalid_frame;
    std::uint8_t wire[kWireSize];
    encode_wire(frame, std::span<std::uint8_t, kWireSize>(wire));
    // struct can_frame has the same layout as the wire format on little-endian hosts; copy
    // through the struct so the kernel sees host byte order everywhere.
    can_frame cf{};
    cf.can_id = get_le<canid_t>(wire);
    cf.len = frame.dlc;
    std::memcpy(cf.data, frame.data.data(), 8);
    // Never blocks (the control loop sends): a full socket buffer or transmit queue is an
    // error now (EAGAIN, ENOBUFS), as is a down interface (ENETDOWN).
    const ssize_t n = ::send(fd_, &cf, sizeof cf, MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(sizeof cf)) return {};
    return {n < 0 ? errno : EIO, std::generic_category()};
  }

  std::error_code receive(Frame& frame, std::chrono::microseconds timeout) noexcept override {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
      pollfd p{fd_, POLLIN, 0};
      const int r =
          ::poll(&p, 1, left.count() <= 0 ? 0 : static_cast<int>((left.count() + 999) / 1000));
      if (r == 0) return TransportError::timeout;
      if (r < 0) {
        if (errno == EINTR) continue;
        return {errno, std::generic_category()};
      }
      // POLLERR too: the read returns the socket's pending error (ENETDOWN when the
      // interface went down) once, then the socket waits for frames again.
      can_frame cf{};
      const ssize_t n = ::recv(fd_, &cf, sizeof cf, MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
        return {errno, std::generic_category()};
      }
      if (n != static_cast<ssize_t>(sizeof cf)) return TransportError::invalid_frame;
      std::uint8_t wire[kWireSize] = {};
      put_le(wire, cf.can_id);
      wire[4] = cf.len;
      std::memcpy(wire + 8, cf.data, 8);
      return decode_wire(wire, frame) ? std::error_code{} : TransportError::invalid_frame;
    }
  }

  const std::string& uri() const noexcept override { return uri_; }

 private:
  int fd_;
  std::string uri_;
};

[[noreturn]] void fail(std::string_view uri, const std::string& what, int err, int fd = -1) {
  if (fd >= 0) ::close(fd);
  std::string message = std::string(uri) + ": " + what + ": " + std::strerror(err);
  if (err == EAFNOSUPPORT)
    message += " (this kernel has no CAN support; use inproc:NAME or the simulated device)";
  throw TransportOpenError(message);
}

}  // namespace

std::unique_ptr<Transport> open_socketcan(std::string_view uri, std::string_view interface,
                                          std::span<const CanFilter> filters) {
  if (interface.size() >= IFNAMSIZ)
    throw TransportOpenError(std::string(uri) + ": interface name too long");
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) fail(uri, "cannot open a CAN socket", errno);

  if (!filters.empty()) {
    // The flags in the mask make a filter match standard data frames only (CanFilter).
    std::vector<can_filter> f;
    for (const CanFilter& c : filters)
      f.push_back({c.id & CAN_SFF_MASK, (c.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG});
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, f.data(),
                     static_cast<socklen_t>(f.size() * sizeof(can_filter))) < 0)
      fail(uri, "cannot set receive filters", errno, fd);
  }
  // Controller problems, bus-off and restarts arrive as error frames (decode_bus_state),
  // whatever the data filters say.
  const can_err_mask_t errors =
      CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_BUSERROR;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors) < 0)
    fail(uri, "cannot enable error frames", errno, fd);

  const std::string name(interface);
  const unsigned index = ::if_nametoindex(name.c_str());
  if (index == 0) fail(uri, "no CAN interface '" + name + "'", errno, fd);
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) < 0)
    fail(uri, "cannot bind to '" + name + "'", errno, fd);
  return std::make_unique<SocketCanTransport>(fd, std::string(uri));
}

}  // namespace ankle::can
