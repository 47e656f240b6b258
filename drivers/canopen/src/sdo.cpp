#include "ankle/canopen/sdo.hpp"

#include <algorithm>
#include <cstdio>

#include "ankle/can/little_endian.hpp"

namespace ankle::canopen {
namespace {

class Category final : public std::error_category {
 public:
  const char* name() const noexcept override { return "sdo"; }
  std::string message(int value) const override {
    const auto code = static_cast<std::uint32_t>(value);
    const char* text = "SDO abort";
    switch (static_cast<SdoAbort>(code)) {
      case SdoAbort::toggle_bit:
        text = "toggle bit not alternated";
        break;
      case SdoAbort::timeout:
        text = "SDO protocol timed out";
        break;
      case SdoAbort::invalid_command:
        text = "command specifier not valid";
        break;
      case SdoAbort::unsupported_access:
        text = "unsupported access to an object";
        break;
      case SdoAbort::write_only:
        text = "attempt to read a write-only object";
        break;
      case SdoAbort::read_only:
        text = "attempt to write a read-only object";
        break;
      case SdoAbort::no_object:
        text = "object does not exist in the object dictionary";
        break;
      case SdoAbort::cannot_map:
        text = "object cannot be mapped to the PDO";
        break;
      case SdoAbort::length_mismatch:
        text = "data type does not match, length does not match";
        break;
      case SdoAbort::no_subindex:
        text = "sub-index does not exist";
        break;
      case SdoAbort::value_range:
        text = "value range of parameter exceeded";
        break;
      case SdoAbort::general:
        text = "general error";
        break;
      case SdoAbort::device_state:
        text = "not possible in the present device state";
        break;
    }
    char buffer[128];
    std::snprintf(buffer, sizeof buffer, "%s (abort 0x%08X)", text, code);
    return buffer;
  }
};

can::Frame frame8(std::uint32_t id, std::uint8_t command, ObjectAddress a) noexcept {
  can::Frame f;
  f.id = id;
  f.dlc = 8;
  f.data[0] = command;
  f.data[1] = static_cast<std::uint8_t>(a.index);
  f.data[2] = static_cast<std::uint8_t>(a.index >> 8);
  f.data[3] = a.subindex;
  return f;
}

void put_u32(can::Frame& f, std::uint32_t v) noexcept {
  can::put_le(f.data.data() + 4, v);
}

std::uint32_t get_u32(const can::Frame& f) noexcept {
  return can::get_le<std::uint32_t>(f.data.data() + 4);
}

ObjectAddress address_of(const can::Frame& f) noexcept {
  return {static_cast<std::uint16_t>(f.data[1] | f.data[2] << 8), f.data[3]};
}

can::Frame segment(std::uint32_t id, std::uint8_t scs, bool toggle,
                   std::span<const std::uint8_t> chunk, bool last) noexcept {
  can::Frame f;
  f.id = id;
  f.dlc = 8;
  const auto n = static_cast<std::uint8_t>(std::min<std::size_t>(chunk.size(), 7));
  f.data[0] =
      static_cast<std::uint8_t>(scs << 5 | (toggle ? 0x10 : 0) | (7 - n) << 1 | (last ? 1 : 0));
  std::copy_n(chunk.begin(), n, f.data.begin() + 1);
  return f;
}

void read_segment(const can::Frame& f, SdoMessage& m) noexcept {
  m.toggle = (f.data[0] & 0x10) != 0;
  m.last = (f.data[0] & 0x01) != 0;
  m.length = static_cast<std::uint8_t>(7 - ((f.data[0] >> 1) & 0x07));
  std::copy_n(f.data.begin() + 1, 7, m.data.begin());
}

// Expedited initiate with data: n (bytes 4..7 not holding data) in bits 3..2 when s is set.
void read_expedited(const can::Frame& f, SdoMessage& m) noexcept {
  const bool size_given = (f.data[0] & 0x01) != 0;
  m.length = size_given ? static_cast<std::uint8_t>(4 - ((f.data[0] >> 2) & 0x03)) : 4;
  std::copy_n(f.data.begin() + 4, 4, m.data.begin());
}

}  // namespace

const std::error_category& sdo_category() noexcept {
  static const Category kCategory;
  return kCategory;
}
std::error_code make_error_code(SdoAbort a) noexcept {
  return sdo_error(static_cast<std::uint32_t>(a));
}
std::error_code sdo_error(std::uint32_t abort_code) noexcept {
  return {static_cast<int>(abort_code), sdo_category()};
}

std::string to_string(ObjectAddress a) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%04X:%02X", a.index, a.subindex);
  return buffer;
}

can::Frame sdo_download_expedited(std::uint8_t node, ObjectAddress a,
                                  std::span<const std::uint8_t> data) noexcept {
  const auto n = static_cast<std::uint8_t>(std::min<std::size_t>(data.size(), 4));
  can::Frame f = frame8(kSdoRequestBase + node, static_cast<std::uint8_t>(0x23 | (4 - n) << 2), a);
  std::copy_n(data.begin(), n, f.data.begin() + 4);
  return f;
}
can::Frame sdo_download_initiate(std::uint8_t node, ObjectAddress a, std::uint32_t size) noexcept {
  can::Frame f = frame8(kSdoRequestBase + node, 0x21, a);
  put_u32(f, size);
  return f;
}
can::Frame sdo_download_segment(std::uint8_t node, bool toggle, std::span<const std::uint8_t> chunk,
                                bool last) noexcept {
  return segment(kSdoRequestBase + node, 0, toggle, chunk, last);
}
can::Frame sdo_upload_initiate(std::uint8_t node, ObjectAddress a) noexcept {
  return frame8(kSdoRequestBase + node, 0x40, a);
}
can::Frame sdo_upload_segment(std::uint8_t node, bool toggle) noexcept {
  can::Frame f =
      frame8(kSdoRequestBase + node, static_cast<std::uint8_t>(0x60 | (toggle ? 0x10 : 0)), {});
  return f;
}
can::Frame sdo_abort(std::uint32_t cob_id, ObjectAddress a, std::uint32_t code) noexcept {
  can::Frame f = frame8(cob_id, 0x80, a);
  put_u32(f, code);
  return f;
}
can::Frame sdo_download_initiate_ok(std::uint8_t node, ObjectAddress a) noexcept {
  return frame8(kSdoResponseBase + node, 0x60, a);
}
can::Frame sdo_download_segment_ok(std::uint8_t node, bool toggle) noexcept {
  return frame8(kSdoResponseBase + node, static_cast<std::uint8_t>(0x20 | (toggle ? 0x10 : 0)), {});
}
can::Frame sdo_upload_expedited(std::uint8_t node, ObjectAddress a,
                                std::span<const std::uint8_t> data) noexcept {
  const auto n = static_cast<std::uint8_t>(std::min<std::size_t>(data.size(), 4));
  can::Frame f = frame8(kSdoResponseBase + node, static_cast<std::uint8_t>(0x43 | (4 - n) << 2), a);
  std::copy_n(data.begin(), n, f.data.begin() + 4);
  return f;
}
can::Frame sdo_upload_initiate_ok(std::uint8_t node, ObjectAddress a, std::uint32_t size) noexcept {
  can::Frame f = frame8(kSdoResponseBase + node, 0x41, a);
  put_u32(f, size);
  return f;
}
can::Frame sdo_upload_segment_data(std::uint8_t node, bool toggle,
                                   std::span<const std::uint8_t> chunk, bool last) noexcept {
  return segment(kSdoResponseBase + node, 0, toggle, chunk, last);
}

SdoMessage decode_sdo_request(const can::Frame& f) noexcept {
  SdoMessage m;
  if (f.dlc != 8 || f.remote || f.error || f.extended) return m;
  const std::uint8_t command = f.data[0];
  switch (command >> 5) {
    case 0:  // download segment
      m.kind = SdoMessage::Kind::download_segment;
      read_segment(f, m);
      return m;
    case 1:  // initiate download
      m.address = address_of(f);
      if (command & 0x02) {
        m.kind = SdoMessage::Kind::download_expedited;
        read_expedited(f, m);
      } else if (command & 0x01) {
        m.kind = SdoMessage::Kind::download_initiate;
        m.value = get_u32(f);
      }
      return m;
    case 2:
      m.kind = SdoMessage::Kind::upload_initiate;
      m.address = address_of(f);
      return m;
    case 3:
      m.kind = SdoMessage::Kind::upload_segment;
      m.toggle = (command & 0x10) != 0;
      return m;
    case 4:
      m.kind = SdoMessage::Kind::abort;
      m.address = address_of(f);
      m.value = get_u32(f);
      return m;
    default:
      return m;
  }
}

SdoMessage decode_sdo_response(const can::Frame& f) noexcept {
  SdoMessage m;
  if (f.dlc != 8 || f.remote || f.error || f.extended) return m;
  const std::uint8_t command = f.data[0];
  switch (command >> 5) {
    case 0:
      m.kind = SdoMessage::Kind::upload_segment_data;
      read_segment(f, m);
      return m;
    case 1:
      m.kind = SdoMessage::Kind::download_segment_ok;
      m.toggle = (command & 0x10) != 0;
      return m;
    case 2:
      m.address = address_of(f);
      if (command & 0x02) {
        m.kind = SdoMessage::Kind::upload_expedited;
        read_expedited(f, m);
      } else if (command & 0x01) {
        m.kind = SdoMessage::Kind::upload_initiate_ok;
        m.value = get_u32(f);
      }
      return m;
    case 3:
      m.kind = SdoMessage::Kind::download_initiate_ok;
      m.address = address_of(f);
      return m;
    case 4:
      m.kind = SdoMessage::Kind::abort;
      m.address = address_of(f);
      m.value = get_u32(f);
      return m;
    default:
      return m;
  }
}

}  // namespace ankle::canopen
