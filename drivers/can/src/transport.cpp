#include "ankle/can/transport.hpp"

#include <linux/can/error.h>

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

}  // namespace

const std::error_category& transport_category() noexcept {
  static const Category kCategory;
  return kCategory;
}

std::error_code make_error_code(TransportError e) noexcept {
  return {static_cast<int>(e), transport_category()};
}

std::unique_ptr<Transport> open_transport(std::string_view uri) {
  const std::size_t colon = uri.find(':');
  const std::string_view scheme = uri.substr(0, colon);
  const std::string_view rest = colon == std::string_view::npos ? "" : uri.substr(colon + 1);
  if (rest.empty())
    throw TransportOpenError("'" + std::string(uri) +
                             "': expected socketcan:IFACE, udp:127.0.0.1:PORT or inproc:NAME");
  if (scheme == "socketcan") return open_socketcan(uri, rest);
  if (scheme == "inproc") return InprocBus::named(rest)->connect(std::string(uri));
  if (scheme == "udp") return open_udp_bus(uri, rest);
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
