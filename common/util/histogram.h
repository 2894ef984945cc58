// A fixed-range histogram of durations in microseconds (1 us bins up to 100 ms; longer ones are
// counted in the last bin and in max()), for step-period percentiles. add() allocates nothing.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace rfdi {

class PeriodHistogram {
 public:
  PeriodHistogram() : bins_(kBins, 0) {}
  void add(double us) {
    const auto b = static_cast<size_t>(std::clamp(us, 0.0, static_cast<double>(kBins - 1)));
    ++bins_[b];
    ++count_;
    max_ = std::max(max_, us);
  }
  // The q-quantile (0 < q <= 1), bin resolution; 0 when empty.
  [[nodiscard]] double quantile(double q) const {
    if (count_ == 0) return 0.0;
    const auto want = static_cast<uint64_t>(std::max<double>(1.0, q * static_cast<double>(count_)));
    uint64_t seen = 0;
    for (size_t b = 0; b < bins_.size(); ++b) {
      seen += bins_[b];
      if (seen >= want) return static_cast<double>(b) + 0.5;
    }
    return max_;
  }
  [[nodiscard]] double max() const { return max_; }
  [[nodiscard]] uint64_t count() const { return count_; }

 private:
  static constexpr size_t kBins = 100000;
  std::vector<uint64_t> bins_;
  uint64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace rfdi
