#include "ankle/can/candump.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace ankle::can {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

std::string format_candump(double timestamp_s, std::string_view interface, const Frame& frame) {
  char stamp[32];
  std::snprintf(stamp, sizeof stamp, "(%.6f) ", timestamp_s);
  std::string line = stamp;
  line.append(interface);
  line.push_back(' ');
  const bool eight = frame.extended || frame.error;
  const std::uint32_t id = frame.error ? (frame.id | 0x20000000U) : frame.id;
  for (int shift = eight ? 28 : 8; shift >= 0; shift -= 4)
    line.push_back(kHex[(id >> shift) & 0xF]);
  line.push_back('#');
  if (frame.remote) {
    line.push_back('R');
    return line;
  }
  for (std::uint8_t i = 0; i < frame.dlc && i < 8; ++i) {
    line.push_back(kHex[frame.data[i] >> 4]);
    line.push_back(kHex[frame.data[i] & 0xF]);
  }
  return line;
}

std::optional<CandumpRecord> parse_candump(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r'))
    line.remove_suffix(1);
  if (line.size() < 4 || line.front() != '(') return std::nullopt;
  const std::size_t close = line.find(") ");
  if (close == std::string_view::npos) return std::nullopt;
  CandumpRecord r;
  const std::string_view stamp = line.substr(1, close - 1);
  const auto [end, ec] = std::from_chars(stamp.data(), stamp.data() + stamp.size(), r.timestamp_s);
  if (ec != std::errc{} || end != stamp.data() + stamp.size()) return std::nullopt;
  // Seconds since the epoch (or since start): nothing before 0 or beyond the year 5000.
  if (!(r.timestamp_s >= 0.0 && r.timestamp_s < 1e11)) return std::nullopt;
  const std::string_view rest = line.substr(close + 2);
  const std::size_t space = rest.find(' ');
  if (space == std::string_view::npos || space == 0) return std::nullopt;
  r.interface = std::string(rest.substr(0, space));
  const std::string_view frame = rest.substr(space + 1);
  const std::size_t hash = frame.find('#');
  if (hash != 3 && hash != 8) return std::nullopt;
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int v = hex_value(frame[i]);
    if (v < 0) return std::nullopt;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  Frame& f = r.frame;
  if (hash == 8) {
    f.error = (id & 0x20000000U) != 0;
    f.extended = !f.error;
    f.id = id & kExtendedIdMask;
  } else {
    if (id > kStandardIdMask) return std::nullopt;
    f.id = id;
  }
  const std::string_view payload = frame.substr(hash + 1);
  if (payload == "R" || (payload.size() == 2 && payload[0] == 'R')) {
    f.remote = true;
    return r;
  }
  if (payload.size() % 2 != 0 || payload.size() > 16) return std::nullopt;
  f.dlc = static_cast<std::uint8_t>(payload.size() / 2);
  for (std::size_t i = 0; i < f.dlc; ++i) {
    const int hi = hex_value(payload[2 * i]), lo = hex_value(payload[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    f.data[i] = static_cast<std::uint8_t>(hi << 4 | lo);
  }
  return r;
}

CandumpWriter::CandumpWriter(const std::filesystem::path& path, std::string interface)
    : file_(std::fopen(path.c_str(), "w")), interface_(std::move(interface)) {
  if (file_ == nullptr)
    throw std::runtime_error(path.string() +
                             ": cannot write the CAN trace: " + std::strerror(errno));
  thread_ = std::thread([this] { run(); });
}

CandumpWriter::~CandumpWriter() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();  // it writes what the ring holds first
  if (const std::uint64_t n = dropped(); n > 0)
    std::fprintf(file_,
                 "# ankle: %llu frame(s) dropped from this trace: its writer fell behind the bus "
                 "(a ring of %zu frames was full)\n",
                 static_cast<unsigned long long>(n), kRingFrames);
  std::fclose(file_);
}

void CandumpWriter::write(double timestamp_s, const Frame& frame) noexcept {
  if (ring_.try_push({timestamp_s, frame})) {
    queued_.fetch_add(1, std::memory_order_release);
  } else {
    dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

void CandumpWriter::flush() {
  const std::uint64_t target = queued_.load(std::memory_order_acquire);
  std::unique_lock lock(mutex_);
  flush_wanted_ = std::max(flush_wanted_, target);
  wake_.notify_one();
  flushed_.wait(lock, [&] { return flushed_up_to_ >= target; });
}

void CandumpWriter::run() {
  // Polled: the producer never signals (a notify is a system call on the bus's thread), so an
  // idle trace costs a wake-up every 2 ms and a frame waits at most that long for the disk.
  static constexpr auto kPoll = std::chrono::milliseconds(2);
  Record r{};
  for (;;) {
    std::uint64_t popped = 0;
    while (ring_.try_pop(r)) {
      write_line(r);
      ++popped;
    }
    std::unique_lock lock(mutex_);
    written_ += popped;
    if (flush_wanted_ > flushed_up_to_ && written_ >= flush_wanted_) {
      std::fflush(file_);
      flushed_up_to_ = written_;
      flushed_.notify_all();
    }
    if (stopping_ && ring_.size() == 0) break;
    if (popped == 0)
      wake_.wait_for(lock, kPoll, [this] { return stopping_ || flush_wanted_ > flushed_up_to_; });
  }
  std::fflush(file_);
}

void CandumpWriter::write_line(const Record& r) {
  const std::string line = format_candump(r.timestamp_s, interface_, r.frame);
  std::fputs(line.c_str(), file_);
  std::fputc('\n', file_);
  const double period_s = flush_period_s_.load(std::memory_order_relaxed);
  if (period_s > 0.0 && r.timestamp_s - flushed_at_s_ >= period_s) {
    std::fflush(file_);
    flushed_at_s_ = r.timestamp_s;
  }
}

std::vector<CandumpRecord> read_candump_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::vector<CandumpRecord> records;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line.front() == '#') continue;
    auto r = parse_candump(line);
    if (!r)
      throw std::runtime_error(path.string() + ":" + std::to_string(number) +
                               ": not a candump record");
    records.push_back(std::move(*r));
  }
  return records;
}

TracingTransport::TracingTransport(std::unique_ptr<Transport> inner,
                                   std::shared_ptr<CandumpWriter> writer,
                                   std::function<double()> clock)
    : inner_(std::move(inner)), writer_(std::move(writer)), clock_(std::move(clock)) {}

std::error_code TracingTransport::send(const Frame& frame) noexcept {
  const std::error_code ec = inner_->send(frame);
  if (!ec || ec == TransportError::queue_full) writer_->write(clock_(), frame);
  return ec;
}

std::error_code TracingTransport::receive(Frame& frame,
                                          std::chrono::microseconds timeout) noexcept {
  const std::error_code ec = inner_->receive(frame, timeout);
  if (!ec) writer_->write(clock_(), frame);
  return ec;
}

}  // namespace ankle::can
