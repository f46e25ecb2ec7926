#include "robdvt/core/timing_histogram.h"

#include <algorithm>
#include <cmath>

namespace robdvt {

void TimingHistogram::record(double value_us) {
  const double clamped = std::clamp(value_us, 0.0, kMaxUs);
  ++bins_[static_cast<int>(clamped / kBinUs)];
  ++count_;
  max_us_ = std::max(max_us_, value_us);
}

double TimingHistogram::percentile(double fraction) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::int64_t>(std::ceil(std::clamp(fraction, 0.0, 1.0) * count_));
  std::int64_t seen = 0;
  for (int bin = 0; bin < kBins; ++bin) {
    seen += bins_[bin];
    if (seen >= std::max<std::int64_t>(rank, 1)) return std::min((bin + 0.5) * kBinUs, max_us_);
  }
  return max_us_;
}

void TimingHistogram::clear() {
  bins_.fill(0);
  count_ = 0;
  max_us_ = 0.0;
}

}  // namespace robdvt
