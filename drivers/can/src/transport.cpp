#include "ankle/can/transport.hpp"

#include <linux/can/error.h>

#include <algorithm>
#include <cerrno>
#include <vector>

#include "ankle/can/socketcan.hpp"
#include "inproc_bus.hpp"
#include "udp_bus.hpp"

namespace ankle::can {
namespace {

class Category final : public std::error_category {
 public:
  const char* name() const noexcept override { return "can-transport"; }
  std::string message(int c) const override {
    switch (static_cast<TransportError>(c)) {
      case TransportError::timeout:
        return "no frame within the timeout";
      case TransportError::closed:
        return "transport closed";
      case TransportError::queue_full:
        return "receive queue full, frame dropped";
      case TransportError::invalid_frame:
        return "invalid frame";
    }
    return "unknown transport error";
  }
};

using Clock = std::chrono::steady_clock;

// Receive filters applied in software, for the transports that carry every frame (UDP,
// in-process): what SocketCAN's kernel filter does, so that the code above sees the same
// frames on every transport and the tests run with the filters the hardware gets.
class FilteredTransport final : public Transport {
 public:
  FilteredTransport(std::unique_ptr<Transport> inner, std::span<const CanFilter> filters)
      : inner_(std::move(inner)), filters_(filters.begin(), filters.end()) {}
  std::error_code send(const Frame& frame) noexcept override { return inner_->send(frame); }
  std::error_code receive(Frame& frame, std::chrono::microseconds timeout) noexcept override {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
      const std::error_code ec = inner_->receive(frame, std::max(left, left.zero()));
      if (ec || frame.error || accepts(filters_, frame)) return ec;
    }
  }
  const std::string& uri() const noexcept override { return inner_->uri(); }

 private:
  std::unique_ptr<Transport> inner_;
  std::vector<CanFilter> filters_;
};

}  // namespace

bool accepts(std::span<const CanFilter> filters, const Frame& frame) noexcept {
  if (filters.empty()) return true;
  if (frame.extended || frame.remote || frame.error) return false;
  for (const CanFilter& f : filters)
    if ((frame.id & f.mask & kStandardIdMask) == (f.id & f.mask & kStandardIdMask)) return true;
  return false;
}

bool is_link_failure(std::error_code ec) noexcept {
  if (!ec) return false;
  if (ec.category() == transport_category()) return ec == TransportError::closed;
  return ec.value() != EINTR;
}

const std::error_category& transport_category() noexcept {
  static const Category kCategory;
  return kCategory;
}

std::error_code make_error_code(TransportError e) noexcept {
  return {static_cast<int>(e), transport_category()};
}

std::unique_ptr<Transport> open_transport(std::string_view uri,
                                          std::span<const CanFilter> receive_filters) {
  const std::size_t colon = uri.find(':');
  const std::string_view scheme = uri.substr(0, colon);
  const std::string_view rest = colon == std::string_view::npos ? "" : uri.substr(colon + 1);
  if (rest.empty())
    throw TransportOpenError("'" + std::string(uri) +
                             "': expected socketcan:IFACE, udp:127.0.0.1:PORT or inproc:NAME");
  if (scheme == "socketcan") return open_socketcan(uri, rest, receive_filters);
  std::unique_ptr<Transport> t;
  if (scheme == "inproc") t = InprocBus::named(rest)->connect(std::string(uri));
  if (scheme == "udp") t = open_udp_bus(uri, rest);
  if (t && receive_filters.empty()) return t;
  if (t) return std::make_unique<FilteredTransport>(std::move(t), receive_filters);
  throw TransportOpenError("'" + std::string(uri) + "': unknown transport '" + std::string(scheme) +
                           "' (socketcan, udp, inproc)");
}

std::string_view to_string(BusState s) noexcept {
  switch (s) {
    case BusState::error_warning:
      return "error_warning";
    case BusState::error_passive:
      return "error_passive";
    case BusState::bus_off:
      return "bus_off";
    case BusState::restarted:
      return "restarted";
    case BusState::error_active:
      return "error_active";
  }
  return "unknown";
}

std::optional<BusState> decode_bus_state(const Frame& f) noexcept {
  if (!f.error) return std::nullopt;
  if (f.id & CAN_ERR_BUSOFF) return BusState::bus_off;
  if (f.id & CAN_ERR_RESTARTED) return BusState::restarted;
  if ((f.id & CAN_ERR_CRTL) && f.dlc >= 2) {
    const std::uint8_t c = f.data[1];
    if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) return BusState::error_passive;
    if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) return BusState::error_warning;
    if (c & CAN_ERR_CRTL_ACTIVE) return BusState::error_active;
  }
  return std::nullopt;
}

}  // namespace ankle::can
