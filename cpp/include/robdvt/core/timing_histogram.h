// Latency histogram for the control tick: O(1) record, no allocation after construction.
// Values in microseconds; resolution 0.1 µs up to kMaxUs, larger values land in the last bin
// (the exact maximum is tracked separately).
#pragma once

#include <array>
#include <cstdint>

namespace robdvt {

class TimingHistogram {
 public:
  static constexpr double kBinUs = 0.1;
  static constexpr double kMaxUs = 2000.0;

  void record(double value_us);                 // real-time safe
  double percentile(double fraction) const;     // fraction in [0, 1]; O(bins), not for the tick
  double max() const { return max_us_; }
  std::int64_t count() const { return count_; }
  void clear();

 private:
  static constexpr int kBins = static_cast<int>(kMaxUs / kBinUs) + 1;
  std::array<std::int64_t, kBins> bins_{};
  std::int64_t count_ = 0;
  double max_us_ = 0.0;
};

}  // namespace robdvt
