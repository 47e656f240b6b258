#include "ankle/canopen/sdo_client.hpp"

#include <algorithm>

namespace ankle::canopen {
namespace {
using Kind = SdoMessage::Kind;
using Clock = std::chrono::steady_clock;

std::string describe(std::uint8_t node, ObjectAddress a, const char* operation) {
  return "node " + std::to_string(node) + ": SDO " + operation + " " + to_string(a);
}
}  // namespace

SdoError::SdoError(std::uint8_t node, ObjectAddress address, const char* operation,
                   std::error_code ec)
    : std::system_error(ec, describe(node, address, operation)), node_(node), address_(address) {}

SdoClient::SdoClient(can::Transport& bus, SdoClientOptions options, FrameSink others)
    : bus_(bus), options_(options), others_(std::move(others)) {}

std::error_code SdoClient::await(std::uint8_t node, SdoMessage& response,
                                 const ObjectAddress* expect) {
  const auto deadline = Clock::now() + options_.timeout;
  can::Frame frame;
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now());
    if (left.count() <= 0) break;
    const std::error_code ec = bus_.receive(frame, left);
    if (ec == can::TransportError::timeout) break;
    if (ec == can::TransportError::invalid_frame) continue;
    if (ec) return ec;
    if (frame.id == kSdoResponseBase + node && !frame.extended) {
      response = decode_sdo_response(frame);
      const bool names_object =
          response.kind == Kind::download_initiate_ok || response.kind == Kind::upload_expedited ||
          response.kind == Kind::upload_initiate_ok || response.kind == Kind::abort;
      if (expect != nullptr && names_object && !(response.address == *expect)) continue;
      if (response.kind == Kind::invalid) return SdoAbort::invalid_command;
      if (response.kind == Kind::abort) return sdo_error(response.value);
      return {};
    }
    if (others_) others_(frame);
  }
  (void)bus_.send(
      sdo_abort(kSdoRequestBase + node, {}, static_cast<std::uint32_t>(SdoAbort::timeout)));
  return SdoAbort::timeout;
}

std::error_code SdoClient::download(std::uint8_t node, ObjectAddress a,
                                    std::span<const std::uint8_t> data) {
  std::error_code ec;
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    ec = download_once(node, a, data);
    if (ec != SdoAbort::timeout) return ec;
  }
  return ec;
}

std::error_code SdoClient::upload(std::uint8_t node, ObjectAddress a,
                                  std::vector<std::uint8_t>& data) {
  std::error_code ec;
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    ec = upload_once(node, a, data);
    if (ec != SdoAbort::timeout) return ec;
  }
  return ec;
}

std::error_code SdoClient::download_once(std::uint8_t node, ObjectAddress a,
                                         std::span<const std::uint8_t> data) {
  SdoMessage r;
  if (data.size() <= 4) {
    if (const auto ec = bus_.send(sdo_download_expedited(node, a, data))) return ec;
    if (const auto ec = await(node, r, &a)) return ec;
    return r.kind == Kind::download_initiate_ok && r.address == a
               ? std::error_code{}
               : make_error_code(SdoAbort::invalid_command);
  }
  if (const auto ec =
          bus_.send(sdo_download_initiate(node, a, static_cast<std::uint32_t>(data.size()))))
    return ec;
  if (const auto ec = await(node, r, &a)) return ec;
  if (r.kind != Kind::download_initiate_ok || !(r.address == a)) return SdoAbort::invalid_command;
  bool toggle = false;
  for (std::size_t offset = 0; offset < data.size(); offset += 7) {
    const std::size_t n = std::min<std::size_t>(7, data.size() - offset);
    const bool last = offset + n == data.size();
    if (const auto ec =
            bus_.send(sdo_download_segment(node, toggle, data.subspan(offset, n), last)))
      return ec;
    if (const auto ec = await(node, r)) return ec;
    if (r.kind != Kind::download_segment_ok) return SdoAbort::invalid_command;
    if (r.toggle != toggle) {
      (void)bus_.send(
          sdo_abort(kSdoRequestBase + node, a, static_cast<std::uint32_t>(SdoAbort::toggle_bit)));
      return SdoAbort::toggle_bit;
    }
    toggle = !toggle;
  }
  return {};
}

std::error_code SdoClient::upload_once(std::uint8_t node, ObjectAddress a,
                                       std::vector<std::uint8_t>& data) {
  data.clear();
  SdoMessage r;
  if (const auto ec = bus_.send(sdo_upload_initiate(node, a))) return ec;
  if (const auto ec = await(node, r, &a)) return ec;
  if (!(r.address == a)) return SdoAbort::invalid_command;
  if (r.kind == Kind::upload_expedited) {
    data.assign(r.data.begin(), r.data.begin() + r.length);
    return {};
  }
  if (r.kind != Kind::upload_initiate_ok) return SdoAbort::invalid_command;
  const std::uint32_t size = r.value;
  bool toggle = false;
  while (true) {
    if (const auto ec = bus_.send(sdo_upload_segment(node, toggle))) return ec;
    if (const auto ec = await(node, r)) return ec;
    if (r.kind != Kind::upload_segment_data) return SdoAbort::invalid_command;
    if (r.toggle != toggle) {
      (void)bus_.send(
          sdo_abort(kSdoRequestBase + node, a, static_cast<std::uint32_t>(SdoAbort::toggle_bit)));
      return SdoAbort::toggle_bit;
    }
    data.insert(data.end(), r.data.begin(), r.data.begin() + r.length);
    if (data.size() > size) return SdoAbort::length_mismatch;
    if (r.last) break;
    toggle = !toggle;
  }
  return data.size() == size ? std::error_code{} : make_error_code(SdoAbort::length_mismatch);
}

}  // namespace ankle::canopen
