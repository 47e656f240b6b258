// Blocking SDO client for configuration (never on the cyclic path): expedited and segmented
// download and upload with a response timeout and retries. Frames that are not this
// transfer's responses are handed to a sink so heartbeats and EMCYs are not lost meanwhile.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "ankle/can/little_endian.hpp"
#include "ankle/can/transport.hpp"
#include "ankle/canopen/sdo.hpp"

namespace ankle::canopen {

struct SdoClientOptions {
  std::chrono::milliseconds timeout{200};  ///< per response
  int retries = 2;                         ///< extra attempts after a timeout (not after an abort)
};

/// An SDO transfer that failed: which node, which object, which way, and why.
class SdoError : public std::system_error {
 public:
  SdoError(std::uint8_t node, ObjectAddress address, const char* operation, std::error_code ec);
  [[nodiscard]] std::uint8_t node() const noexcept { return node_; }
  [[nodiscard]] ObjectAddress address() const noexcept { return address_; }

 private:
  std::uint8_t node_;
  ObjectAddress address_;
};

class SdoClient {
 public:
  using FrameSink = std::function<void(const can::Frame&)>;
  SdoClient(can::Transport& bus, SdoClientOptions options = {}, FrameSink others = {});

  /// Error codes: SdoAbort values (the server's or the client's abort), or transport errors.
  [[nodiscard]] std::error_code download(std::uint8_t node, ObjectAddress a,
                                         std::span<const std::uint8_t> data);
  [[nodiscard]] std::error_code upload(std::uint8_t node, ObjectAddress a,
                                       std::vector<std::uint8_t>& data);

  /// Little-endian integer helpers that throw SdoError.
  template <typename T>
  void write(std::uint8_t node, ObjectAddress a, T value) {
    std::uint8_t bytes[sizeof(T)];
    can::put_le(bytes, value);
    if (const auto ec = download(node, a, bytes)) throw SdoError(node, a, "download", ec);
  }
  template <typename T>
  T read(std::uint8_t node, ObjectAddress a) {
    std::vector<std::uint8_t> bytes;
    if (const auto ec = upload(node, a, bytes)) throw SdoError(node, a, "upload", ec);
    if (bytes.size() != sizeof(T)) throw SdoError(node, a, "upload", SdoAbort::length_mismatch);
    return can::get_le<T>(bytes.data());
  }

 private:
  std::error_code download_once(std::uint8_t node, ObjectAddress a,
                                std::span<const std::uint8_t> data);
  std::error_code upload_once(std::uint8_t node, ObjectAddress a, std::vector<std::uint8_t>& data);
  /// Waits for the node's next SDO response; other frames go to the sink. With `expect`, an
  /// answer that names another object is a late one to an earlier, timed-out request, and
  /// is skipped.
  std::error_code await(std::uint8_t node, SdoMessage& response,
                        const ObjectAddress* expect = nullptr);

  can::Transport& bus_;
  SdoClientOptions options_;
  FrameSink others_;
};

}  // namespace ankle::canopen
