// The least-squares match of the driven pitch against the whole map.
#include "track/global_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace terraloc {

Status GlobalMatchOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(block_m > 0 && window_m >= block_m && min_window_m > 0 && min_window_m <= window_m))
    return fail("global match: need 0 < block_m <= window_m and 0 < min_window_m <= window_m");
  if (!(step_m > 0 && period_s > 0 && exclusion_m > 0 && min_delta_chi2 > 0 && max_chi2_per_block > 0 &&
        fix_sigma_m > 0))
    return fail("global match: step_m, period_s, exclusion_m, min_delta_chi2, max_chi2_per_block must be > 0");
  return Status::Ok();
}

GlobalMatcher::GlobalMatcher(const AttitudeMap& map, const GlobalMatchOptions& opts, const MismatchModel& mismatch)
    : map_(&map), o_(opts) {
  white_block_var_ = std::max(mismatch.white_std_deg * mismatch.white_std_deg, 1e-6) *
                     std::max(1.0, mismatch.white_length_m / o_.block_m);
  offset_var_ = mismatch.offset_std_deg * mismatch.offset_std_deg;
  offset_length_m_ = mismatch.offset_length_m;
}

double GlobalMatcher::block_variance(double span_m) const {
  if (!(offset_var_ > 0) || !(offset_length_m_ > 0)) return white_block_var_;
  const double x = std::max(span_m, o_.block_m) / offset_length_m_;
  // Share of an exponentially correlated offset's variance about its mean over the window.
  const double kept = x < 1e-3 ? x / 3.0 : 1.0 - 2.0 / (x * x) * (x - 1.0 + std::exp(-x));
  return white_block_var_ + offset_var_ * std::max(1.0, offset_length_m_ / o_.block_m) * kept;
}

void GlobalMatcher::step(double t_s, double dt, double pitch_deg, double speed_mps) {
  if (fix_ || !(dt > 0) || !std::isfinite(speed_mps)) return;
  const double ds = speed_mps * dt;
  last_speed_ = speed_mps;
  driven_m_ += ds;
  open_m_ += ds;
  if (std::isfinite(pitch_deg)) {
    open_sum_ += pitch_deg;
    open_n_++;
  }
  while (open_m_ >= o_.block_m) {
    // A block without attitude (an odometer-only stretch) keeps its place as NaN.
    blocks_.push_back(open_n_ > 0 ? open_sum_ / static_cast<double>(open_n_) : NAN);
    open_m_ -= o_.block_m;
    open_sum_ = 0.0;
    open_n_ = 0;
    const auto keep = static_cast<std::size_t>(o_.window_m / o_.block_m);
    while (blocks_.size() > keep) blocks_.pop_front();
  }
  if (t_s - last_search_t_ >= o_.period_s && static_cast<double>(blocks_.size()) * o_.block_m >= o_.min_window_m) {
    last_search_t_ = t_s;
    search();
  }
}

void GlobalMatcher::search() {
  // Block k (k = 0 the newest) covers [e − (k + 1)·block − open, e − k·block − open]
  // before a candidate end position e. The window's mean residual is removed
  // (the map's long-wave offset), so each candidate is scored on shape.
  const std::size_t n = blocks_.size();
  const double span = static_cast<double>(n) * o_.block_m + open_m_;
  struct Best {
    double chi2 = INFINITY;
    SegmentId seg = kNoSegment;
    double s = 0.0;
  };
  Best best;
  std::size_t valid = 0;
  for (double b : blocks_) valid += std::isfinite(b) ? 1 : 0;
  if (valid < 10) return;
  const double block_var = block_variance(span);
  // All candidates' χ², to find the best and the best far from it.
  struct Cand {
    SegmentId seg;
    double s, chi2;
  };
  std::vector<Cand> cands;
  for (SegmentId seg = 0; seg < map_->segment_count(); ++seg) {
    const double len = map_->segment(seg).length_m;
    for (double e = span; e <= len; e += o_.step_m) {
      double sum = 0.0, sum2 = 0.0;
      std::size_t m = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double z = blocks_[n - 1 - k];
        if (!std::isfinite(z)) continue;
        const double c = e - open_m_ - (static_cast<double>(k) + 0.5) * o_.block_m;
        const double d = z - map_->pitch_box_mean(seg, c, o_.block_m);
        sum += d;
        sum2 += d * d;
        ++m;
      }
      const double chi2 = (sum2 - sum * sum / static_cast<double>(m)) / block_var;
      cands.push_back({seg, e, chi2});
      if (chi2 < best.chi2) best = {chi2, seg, e};
    }
  }
  if (best.seg == kNoSegment) return;
  double rival = INFINITY;
  for (const Cand& c : cands)
    if (c.seg != best.seg || std::abs(c.s - best.s) > o_.exclusion_m) rival = std::min(rival, c.chi2);
  const double per_block = best.chi2 / static_cast<double>(valid);
  if (rival - best.chi2 >= o_.min_delta_chi2 && per_block <= o_.max_chi2_per_block)
    fix_ = ParticleFix{best.seg, best.s, o_.fix_sigma_m, last_speed_, 1.0};
}

}  // namespace terraloc
