// One frame interface for every CAN transport (docs/can.md): SocketCAN on real hardware, and an
// in-process bus for the tests and the embedded simulator. Chosen by a URI-like string:
// `socketcan:can0`, `udp:127.0.0.1:PORT` (between processes), `inproc:NAME`.
// send/receive are noexcept and report through std::error_code; opening throws with context.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include "ankle/can/frame.hpp"

namespace ankle::can {

enum class TransportError {
  timeout = 1,  ///< no frame within the receive timeout
  closed,       ///< the other side or the bus is gone
  queue_full,   ///< a receiver's queue overflowed: the frame is lost for that receiver
  invalid_frame,
};
[[nodiscard]] const std::error_category& transport_category() noexcept;
[[nodiscard]] std::error_code make_error_code(TransportError e) noexcept;

class Transport {
 public:
  virtual ~Transport() = default;
  [[nodiscard]] virtual std::error_code send(const Frame& frame) noexcept = 0;
  /// Waits up to `timeout` (0: poll) for a frame sent by another node.
  [[nodiscard]] virtual std::error_code receive(Frame& frame,
                                                std::chrono::microseconds timeout) noexcept = 0;
  /// The URI it was opened with, for logs and errors.
  [[nodiscard]] virtual const std::string& uri() const noexcept = 0;
};

/// A receive filter on standard (11-bit) data frames, as SocketCAN applies it: a frame passes
/// when `frame.id & mask == id & mask`. Extended, remote and error frames never match a
/// filter (error frames have their own switch), so a node on an 11-bit CANopen network does
/// not mistake a 29-bit frame whose low bits look like one of its COB-IDs for it.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = kStandardIdMask;
};

/// True when `frame` passes `filters` (an empty set passes every frame).
[[nodiscard]] bool accepts(std::span<const CanFilter> filters, const Frame& frame) noexcept;

/// True when an error from send() or receive() means the transport itself fails: the
/// interface is down or gone, its transmit queue is full (nobody acknowledges), the socket
/// broke, the bus closed. Not a timeout, not one invalid frame, not a lost frame.
[[nodiscard]] bool is_link_failure(std::error_code ec) noexcept;

/// A transport that could not be opened; the message names the URI and the cause.
class TransportOpenError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Opens `socketcan:IFACE`, `udp:127.0.0.1:PORT` or `inproc:NAME`; throws TransportOpenError.
/// With `receive_filters`, receive() gives only the data frames they pass, and error frames:
/// the kernel filters on SocketCAN (CAN_RAW_FILTER), the transport itself on the others, so
/// every transport delivers the same frames.
[[nodiscard]] std::unique_ptr<Transport> open_transport(
    std::string_view uri, std::span<const CanFilter> receive_filters = {});

/// CAN controller states reported by SocketCAN error frames.
enum class BusState { error_warning, error_passive, bus_off, restarted, error_active };
[[nodiscard]] std::string_view to_string(BusState s) noexcept;

/// The bus-state event an error frame carries, if any (controller state, bus-off,
/// restarted; other error classes such as protocol or ACK errors give nullopt).
[[nodiscard]] std::optional<BusState> decode_bus_state(const Frame& error_frame) noexcept;

}  // namespace ankle::can

template <>
struct std::is_error_code_enum<ankle::can::TransportError> : std::true_type {};
