// SimNode's SDO server: expedited and segmented transfers, and the checks a device makes before
// it takes a value (object, access, length, then the value and the state it may change in), with
// the abort codes of CiA 301 (docs/can.md, "The simulated nodes").
#include <algorithm>

#include "ankle/sim/sim_node.hpp"
#include "node_objects.hpp"

namespace ankle::sim {

using canopen::SdoAbort;
using canopen::SdoMessage;
using detail::kCobExtended;
using detail::kCobInvalid;
using detail::kIndexEmcyCobId;
using detail::kIndexSyncCobId;
using detail::u32;

bool SimNode::missing(std::uint16_t index) const noexcept {
  return std::find(quirks_.missing_objects.begin(), quirks_.missing_objects.end(), index) !=
         quirks_.missing_objects.end();
}

std::error_code SimNode::check_communication_object(ObjectAddress a,
                                                    std::span<const std::uint8_t> data) {
  switch (a.index) {
    case canopen::kIndexErrorHistory:  // sub-index 0 takes 0 only: clear the history
      return data[0] == 0 ? std::error_code{} : SdoAbort::value_range;
    case kIndexSyncCobId:  // a SYNC consumer: it cannot produce SYNC, nor take 29-bit frames
      return (u32(data) & (0x40000000U | kCobExtended)) != 0 ? SdoAbort::value_range
                                                             : std::error_code{};
    case kIndexEmcyCobId: {
      const std::uint32_t now = od_.get<std::uint32_t>(a), next = u32(data);
      if (next & kCobExtended) return SdoAbort::value_range;
      // The CAN-ID may change only while the EMCY is not valid (CiA 301).
      const bool valid = (now & kCobInvalid) == 0 && (next & kCobInvalid) == 0;
      return valid && (now & 0x7FF) != (next & 0x7FF) ? SdoAbort::value_range : std::error_code{};
    }
    case canopen::kIndexConsumerHeartbeat:  // bits 24..31 are reserved
      return (u32(data) & 0xFF000000U) != 0 ? SdoAbort::value_range : std::error_code{};
    case canopen::kIndexErrorBehaviour:  // 0 pre-operational, 1 no change, 2 stopped
      return data[0] > 2 ? SdoAbort::value_range : std::error_code{};
    default:
      return check_pdo_download(a, data);
  }
}

std::error_code SimNode::download(ObjectAddress a, std::span<const std::uint8_t> data,
                                  std::vector<can::Frame>& out) {
  if (missing(a.index)) return SdoAbort::no_object;
  for (const RefusedWrite& r : refused_)
    if (r.address == a) return canopen::sdo_error(r.abort_code);
  // As a device checks: the object, its access, its length; then the value, then the state.
  if (const auto ec = od_.check_write(a, data.size())) return ec;
  if (const auto ec = check_communication_object(a, data)) return ec;
  if (const auto ec = check_download(a, data)) return ec;
  if (const auto ec = od_.write(a, data)) return ec;
  if (a == ObjectAddress{canopen::kIndexErrorHistory, 0}) {
    for (std::uint8_t sub = 1; sub <= kHistoryDepth; ++sub)
      od_.set<std::uint32_t>({canopen::kIndexErrorHistory, sub}, 0);
  }
  if (a.index == canopen::kIndexConsumerHeartbeat) watching_ = false;  // re-armed by the next
  pdo_written(a);
  on_written(a, out);
  return {};
}

std::error_code SimNode::upload(ObjectAddress a, std::vector<std::uint8_t>& value) const {
  if (missing(a.index)) return SdoAbort::no_object;
  if (const auto ec = od_.read(a, value)) return ec;
  // A firmware that reports its TPDO2 mapping wrongly: the first entry's sub-index is off.
  if (quirks_.tpdo2_mapping_reads_back_different && a == ObjectAddress{0x1A01, 1} &&
      value.size() == 4 && u32(value) != 0)
    ++value[1];
  return {};
}

void SimNode::handle_sdo(const can::Frame& f, std::vector<can::Frame>& out) {
  const SdoMessage m = canopen::decode_sdo_request(f);
  auto abort = [&](ObjectAddress a, std::error_code ec) {
    transfer_.active = false;
    out.push_back(canopen::sdo_abort(canopen::kSdoResponseBase + id_, a,
                                     static_cast<std::uint32_t>(ec.value())));
  };
  switch (m.kind) {
    case SdoMessage::Kind::download_expedited:
      if (const auto ec = download(m.address, std::span(m.data.data(), m.length), out))
        return abort(m.address, ec);
      out.push_back(canopen::sdo_download_initiate_ok(id_, m.address));
      return;
    case SdoMessage::Kind::download_initiate:
      // An object that is not there or not writable is refused at once, not after the data.
      if (missing(m.address.index)) return abort(m.address, SdoAbort::no_object);
      if (const auto ec = od_.check_write(m.address, std::nullopt)) return abort(m.address, ec);
      transfer_ = {true, false, false, m.address, m.value, {}, 0};
      out.push_back(canopen::sdo_download_initiate_ok(id_, m.address));
      return;
    case SdoMessage::Kind::download_segment: {
      if (!transfer_.active || transfer_.upload) return abort({}, SdoAbort::invalid_command);
      if (m.toggle != transfer_.toggle) return abort(transfer_.address, SdoAbort::toggle_bit);
      transfer_.buffer.insert(transfer_.buffer.end(), m.data.begin(), m.data.begin() + m.length);
      if (transfer_.buffer.size() > transfer_.size)
        return abort(transfer_.address, SdoAbort::length_mismatch);
      if (m.last) {
        transfer_.active = false;
        if (transfer_.buffer.size() != transfer_.size)
          return abort(transfer_.address, SdoAbort::length_mismatch);
        if (const auto ec = download(transfer_.address, transfer_.buffer, out))
          return abort(transfer_.address, ec);
      }
      out.push_back(canopen::sdo_download_segment_ok(id_, transfer_.toggle));
      transfer_.toggle = !transfer_.toggle;
      return;
    }
    case SdoMessage::Kind::upload_initiate: {
      std::vector<std::uint8_t> value;
      if (const auto ec = upload(m.address, value)) return abort(m.address, ec);
      // Expedited carries 1..4 bytes; an empty value (a domain) goes segmented, size 0.
      if (!value.empty() && value.size() <= 4) {
        out.push_back(canopen::sdo_upload_expedited(id_, m.address, value));
        return;
      }
      transfer_ = {
          true, true, false, m.address, static_cast<std::uint32_t>(value.size()), std::move(value),
          0};
      out.push_back(canopen::sdo_upload_initiate_ok(id_, m.address, transfer_.size));
      return;
    }
    case SdoMessage::Kind::upload_segment: {
      if (!transfer_.active || !transfer_.upload) return abort({}, SdoAbort::invalid_command);
      if (m.toggle != transfer_.toggle) return abort(transfer_.address, SdoAbort::toggle_bit);
      const std::size_t n = std::min<std::size_t>(7, transfer_.buffer.size() - transfer_.offset);
      const bool last = transfer_.offset + n == transfer_.buffer.size();
      out.push_back(canopen::sdo_upload_segment_data(
          id_, transfer_.toggle, std::span(transfer_.buffer.data() + transfer_.offset, n), last));
      transfer_.offset += n;
      transfer_.toggle = !transfer_.toggle;
      if (last) transfer_.active = false;
      return;
    }
    case SdoMessage::Kind::abort:
      transfer_.active = false;
      return;
    default:
      return abort(m.address, SdoAbort::invalid_command);
  }
}

}  // namespace ankle::sim
