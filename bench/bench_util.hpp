// Small helpers shared by the bus benchmarks.
#pragma once

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace sm::bench {

struct Stats {
  double median_us = 0, p99_us = 0;
  std::size_t n = 0;
};

inline Stats summarize(std::vector<double> us) {
  Stats s;
  s.n = us.size();
  if (us.empty()) return s;
  std::sort(us.begin(), us.end());
  s.median_us = us[us.size() / 2];
  s.p99_us = us[std::min(us.size() - 1, static_cast<std::size_t>(us.size() * 0.99))];
  return s;
}

inline void print_rtt(const std::string& label, const std::string& what, const Stats& s) {
  std::printf("%-28s round trip %-6s median %9.1f us   p99 %9.1f us   (n=%zu)\n", label.c_str(), what.c_str(), s.median_us, s.p99_us, s.n);
}

inline void print_rate(const std::string& label, const std::string& what, double hz, unsigned long long frames, double seconds) {
  std::printf("%-28s throughput %-12s %8.1f Hz   (%llu frames received in %.2f s)\n", label.c_str(), what.c_str(), hz, frames, seconds);
}

}  // namespace sm::bench
