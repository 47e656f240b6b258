// Bus traces in the `candump -l` log format, e.g. `(1700000000.123456) can0 181#2700E8030000`,
// so can-utils' canplayer and log2asc read them. Formatting and the file are the trace writer
// thread's; the thread driving the bus only hands frames over a lock-free ring.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "ankle/can/frame.hpp"
#include "ankle/can/spsc_ring.hpp"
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

/// Appends candump lines to a file, from a writer thread of its own: write() only copies the
/// frame into a preallocated lock-free ring (wait-free, allocation-free, no system call), so
/// that the thread driving the bus (the control loop, the simulator) never waits on the disk.
/// A full ring drops the frame and counts it (dropped()); the trace then ends with a comment
/// line saying how many were dropped, which candump's readers (canplayer, log2asc,
/// read_candump_file) skip. Throws std::runtime_error when the file cannot be opened.
class CandumpWriter {
 public:
  /// Frames the ring holds: about 1.5 s of a busy bus at 500 Hz (~11 frames a cycle).
  static constexpr std::size_t kRingFrames = 16384;

  explicit CandumpWriter(const std::filesystem::path& path, std::string interface = "can0");
  /// Writes what the ring still holds and the drops' line (if any), and closes the file.
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  /// Queues one frame for the trace. One producer thread at a time (the one driving the bus).
  void write(double timestamp_s, const Frame& frame) noexcept;
  /// Waits until every frame queued before the call is in the file, flushed. Not for the
  /// thread driving the bus.
  void flush();
  /// From now on the writer also flushes once the timestamps have moved on by `period_s`
  /// since the last flush, so a reader can follow the trace while it grows (0: only on
  /// flush()).
  void set_flush_period(double period_s) noexcept {
    flush_period_s_.store(period_s, std::memory_order_relaxed);
  }
  /// Frames dropped because the ring was full (the writer fell behind the bus).
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  struct Record {
    double timestamp_s;
    Frame frame;
  };
  void run();
  void write_line(const Record& r);

  std::FILE* file_;
  std::string interface_;
  std::atomic<double> flush_period_s_{0.0};
  double flushed_at_s_ = 0.0;  // the writer thread's
  SpscRing<Record, kRingFrames> ring_;
  std::atomic<std::uint64_t> queued_{0}, dropped_{0};

  std::mutex mutex_;  // what follows; never taken by write()
  std::condition_variable wake_, flushed_;
  std::uint64_t written_ = 0, flush_wanted_ = 0, flushed_up_to_ = 0;
  bool stopping_ = false;
  std::thread thread_;
};

/// Every record of a candump log (comment lines, starting with '#', skipped); throws
/// std::runtime_error naming the first bad line.
[[nodiscard]] std::vector<CandumpRecord> read_candump_file(const std::filesystem::path& path);

/// A transport that traces every frame it sends and receives (the whole bus, as candump
/// sees it) with the time `clock` gives, in seconds. Tracing adds no wait to send() and
/// receive(): the writer queues (CandumpWriter::write).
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
