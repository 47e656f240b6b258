// CiA 301 SDO protocol framing: expedited and segmented download and upload, and abort, as
// pure encode/decode functions shared by the master's client and the simulator's server.
// Errors are std::error_code values in the SDO category whose value is the abort code.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <system_error>

#include "ankle/can/frame.hpp"

namespace ankle::canopen {

/// CiA 301 abort codes used by this project.
enum class SdoAbort : std::uint32_t {
  toggle_bit = 0x05030000,
  timeout = 0x05040000,
  invalid_command = 0x05040001,
  unsupported_access = 0x06010000,
  write_only = 0x06010001,
  read_only = 0x06010002,
  no_object = 0x06020000,
  cannot_map = 0x06040041,
  length_mismatch = 0x06070010,
  no_subindex = 0x06090011,
  value_range = 0x06090030,
  general = 0x08000000,
  device_state = 0x08000022,
};
[[nodiscard]] const std::error_category& sdo_category() noexcept;
[[nodiscard]] std::error_code make_error_code(SdoAbort a) noexcept;
/// Any abort code, also ones without an SdoAbort name.
[[nodiscard]] std::error_code sdo_error(std::uint32_t abort_code) noexcept;

struct ObjectAddress {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  friend bool operator==(const ObjectAddress&, const ObjectAddress&) = default;
};
/// "0x1600:01"
[[nodiscard]] std::string to_string(ObjectAddress a);

inline constexpr std::uint32_t kSdoRequestBase = 0x600;   ///< client → server, + node id
inline constexpr std::uint32_t kSdoResponseBase = 0x580;  ///< server → client, + node id

// Client requests.
[[nodiscard]] can::Frame sdo_download_expedited(std::uint8_t node, ObjectAddress a,
                                                std::span<const std::uint8_t> data) noexcept;
[[nodiscard]] can::Frame sdo_download_initiate(std::uint8_t node, ObjectAddress a,
                                               std::uint32_t size) noexcept;
[[nodiscard]] can::Frame sdo_download_segment(std::uint8_t node, bool toggle,
                                              std::span<const std::uint8_t> chunk,
                                              bool last) noexcept;
[[nodiscard]] can::Frame sdo_upload_initiate(std::uint8_t node, ObjectAddress a) noexcept;
[[nodiscard]] can::Frame sdo_upload_segment(std::uint8_t node, bool toggle) noexcept;
/// Abort in either direction: `cob_id` is 0x600+node (client) or 0x580+node (server).
[[nodiscard]] can::Frame sdo_abort(std::uint32_t cob_id, ObjectAddress a,
                                   std::uint32_t code) noexcept;

// Server responses.
[[nodiscard]] can::Frame sdo_download_initiate_ok(std::uint8_t node, ObjectAddress a) noexcept;
[[nodiscard]] can::Frame sdo_download_segment_ok(std::uint8_t node, bool toggle) noexcept;
[[nodiscard]] can::Frame sdo_upload_expedited(std::uint8_t node, ObjectAddress a,
                                              std::span<const std::uint8_t> data) noexcept;
[[nodiscard]] can::Frame sdo_upload_initiate_ok(std::uint8_t node, ObjectAddress a,
                                                std::uint32_t size) noexcept;
[[nodiscard]] can::Frame sdo_upload_segment_data(std::uint8_t node, bool toggle,
                                                 std::span<const std::uint8_t> chunk,
                                                 bool last) noexcept;

/// A decoded SDO message of either direction.
struct SdoMessage {
  enum class Kind : std::uint8_t {
    invalid,
    download_expedited,  ///< request with data (≤ 4 bytes)
    download_initiate,   ///< request announcing a segmented transfer of `size` bytes
    download_segment,    ///< request segment
    download_initiate_ok,
    download_segment_ok,
    upload_initiate,     ///< request
    upload_segment,      ///< request
    upload_expedited,    ///< response with data
    upload_initiate_ok,  ///< response announcing `size` bytes in segments
    upload_segment_data,
    abort,
  };
  Kind kind = Kind::invalid;
  ObjectAddress address;
  std::uint32_t value = 0;  ///< size (initiate) or abort code
  bool toggle = false;
  bool last = false;
  std::uint8_t length = 0;  ///< data bytes in `data`
  std::array<std::uint8_t, 7> data{};
};

/// Decodes a client request (on 0x600+node); Kind::invalid on anything malformed.
[[nodiscard]] SdoMessage decode_sdo_request(const can::Frame& frame) noexcept;
/// Decodes a server response (on 0x580+node); Kind::invalid on anything malformed.
[[nodiscard]] SdoMessage decode_sdo_response(const can::Frame& frame) noexcept;

}  // namespace ankle::canopen

template <>
struct std::is_error_code_enum<ankle::canopen::SdoAbort> : std::true_type {};
