// How long the writer's transactions take (their statements and the commit, fsync included) and
// how many samples each carries: what the records lag is made of (bench/records_scale.py reads
// the line ankle-records prints at its stop). A fixed log-scale histogram, so a service that
// runs for months keeps a few hundred bytes; its quantiles are a bucket's upper edge (±19 %).
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <sstream>
#include <string>

namespace ankle::clinic {

class TransactionTimes {
 public:
  /// One committed transaction of `samples` samples that took `took`.
  void add(std::chrono::steady_clock::duration took, std::size_t samples) {
    const double ms = std::chrono::duration<double, std::milli>(took).count();
    const std::lock_guard lock(mutex_);
    ++buckets_[bucket(ms)];
    ++transactions_;
    samples_ += samples;
    if (samples > most_samples_) most_samples_ = samples;
    if (ms > max_ms_) max_ms_ = ms;
  }

  /// "N (S samples, at most M in one), ms p50 A / p99 B / max C"
  [[nodiscard]] std::string summary() const {
    const std::lock_guard lock(mutex_);
    std::ostringstream out;
    out.precision(3);
    out << transactions_ << " (" << samples_ << " samples, at most " << most_samples_
        << " in one), ms p50 " << quantile_ms(0.5) << " / p99 " << quantile_ms(0.99) << " / max "
        << max_ms_;
    return out.str();
  }

 private:
  /// Bucket i holds (edge(i-1), edge(i)]: four a doubling from 0.1 ms, the last open.
  static constexpr std::size_t kBuckets = 72;
  static double edge_ms(std::size_t i) { return 0.1 * std::exp2(static_cast<double>(i) / 4.0); }
  static std::size_t bucket(double ms) {
    if (ms <= 0.1) return 0;
    const auto i = static_cast<std::size_t>(std::ceil(4.0 * std::log2(ms / 0.1)));
    return i < kBuckets ? i : kBuckets - 1;
  }
  /// The upper edge of the bucket holding the q-quantile (the largest seen for the last one).
  [[nodiscard]] double quantile_ms(double q) const {
    if (transactions_ == 0) return 0.0;
    const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(transactions_)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBuckets; ++i) {
      seen += buckets_[i];
      if (seen >= rank) return i + 1 == kBuckets ? max_ms_ : std::min(edge_ms(i), max_ms_);
    }
    return max_ms_;
  }

  mutable std::mutex mutex_;
  std::array<std::uint64_t, kBuckets> buckets_{};
  std::uint64_t transactions_ = 0, samples_ = 0;
  std::size_t most_samples_ = 0;
  double max_ms_ = 0.0;
};

}  // namespace ankle::clinic
