// The latency figures the latency drivers print (ankle-ws-latency, ankle-dds-latency):
// p50, p99 and max in milliseconds, from latencies in seconds.
#pragma once

#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

namespace ankle::bench {

/// {"latency_p50_ms","latency_p99_ms","latency_max_ms"}; zeros when there is no sample.
inline nlohmann::json latency_summary_ms(std::vector<double> latencies_s) {
  std::sort(latencies_s.begin(), latencies_s.end());
  const auto pct_ms = [&latencies_s](double p) {
    if (latencies_s.empty()) return 0.0;
    const auto i = std::min(latencies_s.size() - 1,
                            static_cast<std::size_t>(p * static_cast<double>(latencies_s.size())));
    return latencies_s[i] * 1e3;
  };
  return {{"latency_p50_ms", pct_ms(0.5)},
          {"latency_p99_ms", pct_ms(0.99)},
          {"latency_max_ms", latencies_s.empty() ? 0.0 : latencies_s.back() * 1e3}};
}

}  // namespace ankle::bench
