// Bus traces in the `candump -l` log format, e.g. `(1700000000.123456) can0 181#2700E8030000`,
// so can-utils' canplayer and log2asc read them. Formatting is for the trace writer thread,
// never for the control loop.
#pragma once

#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/can/transport.hpp"

namespace ankle::can {

struct CandumpRecord {
  double timestamp_s = 0.0;
  std::string interface;
  Frame frame;
};

/// One log line without the newline. Standard ids print as 3 hex digits, extended and error
/// frames as 8 (error frames with the CAN_ERR_FLAG bit, as candump does); RTR as `#R`.
[[nodiscard]] std::string format_candump(double timestamp_s, std::string_view interface,
                                         const Frame& frame);

/// Parses one log line; nullopt when it is not a classic-CAN candump record.
[[nodiscard]] std::optional<CandumpRecord> parse_candump(std::string_view line);

/// Appends candump lines to a file through a stdio buffer. Throws std::runtime_error when the
/// file cannot be opened. Not for the control loop (it may block on the disk).
class CandumpWriter {
 public:
  explicit CandumpWriter(const std::filesystem::path& path, std::string interface = "can0");
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;
  void write(double timestamp_s, const Frame& frame);
  void flush();
  /// From now on write() also flushes once the timestamps have moved on by `period_s` since
  /// the last flush, so a reader can follow the trace while it grows (0: only on flush()).
  void set_flush_period(double period_s) noexcept { flush_period_s_ = period_s; }

 private:
  std::FILE* file_;
  std::string interface_;
  double flush_period_s_ = 0.0;
  double flushed_at_s_ = 0.0;
};

/// Every record of a candump log; throws std::runtime_error naming the first bad line.
[[nodiscard]] std::vector<CandumpRecord> read_candump_file(const std::filesystem::path& path);

/// A transport that traces every frame it sends and receives (the whole bus, as candump
/// sees it) with the time `clock` gives, in seconds.
class TracingTransport final : public Transport {
 public:
  TracingTransport(std::unique_ptr<Transport> inner, std::shared_ptr<CandumpWriter> writer,
                   std::function<double()> clock);
  std::error_code send(const Frame& frame) noexcept override;
  std::error_code receive(Frame& frame, std::chrono::microseconds timeout) noexcept override;
  const std::string& uri() const noexcept override { return inner_->uri(); }

 private:
  std::unique_ptr<Transport> inner_;
  std::shared_ptr<CandumpWriter> writer_;
  std::function<double()> clock_;
};

}  // namespace ankle::can
