// The least-squares match of the driven pitch against the whole map.
#include "track/global_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <system_error>
#include <vector>

namespace terraloc {

Status GlobalMatchOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(block_m > 0 && window_m >= block_m && min_window_m > 0 && min_window_m <= window_m))
    return fail("global match: need 0 < block_m <= window_m and 0 < min_window_m <= window_m");
  if (!(step_m > 0 && period_s > 0 && exclusion_m > 0 && min_delta_chi2 > 0 && max_chi2_per_block > 0 &&
        fix_sigma_m > 0))
    return fail("global match: step_m, period_s, exclusion_m, min_delta_chi2, max_chi2_per_block must be > 0");
  if (!(verdict_delay_s >= 0 && verdict_delay_s < period_s))
    return fail("global match: verdict_delay_s must be in [0, period_s)");
  if (!(mode_halfwidth_m > 0 && block_noise_deg > 0 && scale_steps >= 0 && scale_steps <= 10 && scale_step >= 0 &&
        scale_step * scale_steps < 0.2))
    return fail("global match: need mode_halfwidth_m > 0, block_noise_deg > 0, 0 <= scale_steps <= 10, "
                "0 <= scale_step and scale_step * scale_steps < 0.2");
  return Status::Ok();
}

GlobalMatcher::GlobalMatcher(const AttitudeMap& map, const GlobalMatchOptions& opts, const MismatchModel& mismatch)
    : map_(&map), o_(opts) {
  white_var_ = std::max(mismatch.white_std_deg * mismatch.white_std_deg, 1e-6);
  white_length_m_ = mismatch.white_length_m > 0 ? mismatch.white_length_m : o_.block_m;
  offset_var_ = std::max(mismatch.offset_std_deg * mismatch.offset_std_deg, 1e-6);
  offset_length_m_ = mismatch.offset_length_m > 0 ? mismatch.offset_length_m : o_.block_m;
  noise_var_ = o_.block_noise_deg * o_.block_noise_deg;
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
  if (pending_ && t_s >= pending_->due_t) {
    take_pending();
    if (fix_) return;
  }
  if (!pending_ && t_s - last_search_t_ >= o_.period_s &&
      static_cast<double>(blocks_.size()) * o_.block_m >= o_.min_window_m) {
    last_search_t_ = t_s;
    auto run = [this, w = window()] { return search(w); };
    std::future<std::optional<Found>> found;
    try {
      found = std::async(o_.background ? std::launch::async : std::launch::deferred, run);
    } catch (const std::system_error&) {
      // No thread to be had (a process at its limit): the same search on the
      // caller's thread at the verdict, the same answer, never an exception
      // out of one vehicle's sample.
      found = std::async(std::launch::deferred, std::move(run));
    }
    pending_ = Pending{t_s + o_.verdict_delay_s, driven_m_, std::move(found)};
  }
}

void GlobalMatcher::take_pending() {
  const std::optional<Found> f = pending_->found.get();
  const double moved = driven_m_ - pending_->driven_m;
  pending_.reset();
  searches_++;
  if (!f) return;
  // The vehicle drove on while the search ran: the fix moves with it (to
  // the segment's end at most; the bank takes it from there).
  const double len = map_->segment(f->seg).length_m;
  fix_ = ParticleFix{f->seg, std::min(f->s_m + moved, len), f->sigma_m, last_speed_, 1.0};
}

GlobalMatcher::Window GlobalMatcher::window() const {
  return Window{std::vector<double>(blocks_.begin(), blocks_.end()), open_m_};
}

std::size_t GlobalMatcher::valid_blocks() const {
  std::size_t v = 0;
  for (double b : blocks_) v += std::isfinite(b) ? 1 : 0;
  return v;
}

GlobalMatcher::Gains GlobalMatcher::gains(const Window& win) const {
  // The filter's gains depend only on which blocks have a measurement, the
  // same for every candidate: computed once per search.
  const std::vector<double>& blocks = win.blocks;
  Gains g;
  const std::size_t n = blocks.size();
  g.fo = std::exp(-o_.block_m / offset_length_m_);
  g.fw = std::exp(-o_.block_m / white_length_m_);
  const double qo = offset_var_ * (1 - g.fo * g.fo), qw = white_var_ * (1 - g.fw * g.fw);
  g.k.resize(n);
  double p00 = offset_var_, p01 = 0.0, p11 = white_var_;
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0) {
      p00 = g.fo * g.fo * p00 + qo;
      p01 = g.fo * g.fw * p01;
      p11 = g.fw * g.fw * p11 + qw;
    }
    if (!std::isfinite(blocks[k])) {
      g.k[k] = {0, 0, 0};
      continue;
    }
    g.valid++;
    g.z_sum += blocks[k];
    const double S = p00 + 2 * p01 + p11 + noise_var_;
    const double h0 = p00 + p01, h1 = p01 + p11;
    g.k[k] = {h0 / S, h1 / S, S};
    p00 -= h0 * h0 / S;
    p01 -= h0 * h1 / S;
    p11 -= h1 * h1 / S;
  }
  return g;
}

double GlobalMatcher::score(const Window& win, const Gains& g, SegmentId seg, double e, double bound) const {
  const std::vector<double>& blocks = win.blocks;
  const double open_m = win.open_m;
  const std::size_t n = blocks.size();
  const double span = static_cast<double>(n) * o_.block_m + open_m;
  double best = INFINITY;
  for (int si = -o_.scale_steps; si <= o_.scale_steps; ++si) {
    const double sc = 1.0 + si * o_.scale_step;
    if (e - span * sc < 0) continue;  // the window would begin before the segment
    const double w = o_.block_m * sc;
    auto centre = [&](std::size_t k) { return e - (span - (static_cast<double>(k) + 0.5) * o_.block_m) * sc; };
    // The mean residual over the blocks with a pitch: the map's part is the
    // mean over the whole run of blocks (one integral) less the blocks without.
    const double run_m = static_cast<double>(n) * w;
    double map_sum = map_->pitch_box_mean(seg, e - open_m * sc - 0.5 * run_m, run_m) * static_cast<double>(n);
    for (std::size_t k = 0; k < n; ++k)
      if (g.k[k].s == 0) map_sum -= map_->pitch_box_mean(seg, centre(k), w);
    const double mean = (g.z_sum - map_sum) / static_cast<double>(g.valid);
    // The filter along the blocks; a candidate past the bound is no longer
    // a contender (χ² only grows), so its score stops there.
    double x0 = 0.0, x1 = 0.0, chi2 = 0.0;
    for (std::size_t k = 0; k < n && chi2 <= bound; ++k) {
      x0 *= g.fo;
      x1 *= g.fw;
      if (g.k[k].s == 0) continue;
      const double nu = blocks[k] - map_->pitch_box_mean(seg, centre(k), w) - mean - x0 - x1;
      chi2 += nu * nu / g.k[k].s;
      x0 += g.k[k].k0 * nu;
      x1 += g.k[k].k1 * nu;
    }
    best = std::min(best, chi2);
  }
  return best;
}

double GlobalMatcher::score(SegmentId seg, double end_s) const {
  const Window w = window();
  const Gains g = gains(w);
  if (g.valid == 0) return NAN;
  return score(w, g, seg, end_s, INFINITY);
}

std::optional<GlobalMatcher::Found> GlobalMatcher::search(const Window& w) const {
  const Gains g = gains(w);
  if (g.valid < 10) return std::nullopt;
  const double span = static_cast<double>(w.blocks.size()) * o_.block_m + w.open_m;
  struct Cand {
    SegmentId seg;
    double s, chi2;
  };
  std::vector<Cand> cands;
  Cand best{kNoSegment, 0.0, INFINITY};
  // Past best + this a candidate can be neither the best, nor a rival that
  // blocks a fix (the margin is at most max_chi2_per_block times
  // min_delta_chi2), nor inside the fix's bowl: its score may stop there.
  const double reach = o_.min_delta_chi2 * o_.max_chi2_per_block + 1.0;
  for (SegmentId seg = 0; seg < map_->segment_count(); ++seg) {
    const double len = map_->segment(seg).length_m;
    for (double e = span * (1.0 - o_.scale_steps * o_.scale_step); e <= len; e += o_.step_m) {
      const double chi2 = score(w, g, seg, e, best.chi2 + reach);
      if (!std::isfinite(chi2)) continue;
      cands.push_back({seg, e, chi2});
      if (chi2 < best.chi2) best = {seg, e, chi2};
    }
  }
  if (best.seg == kNoSegment) return std::nullopt;
  // The rival: the best other mode (a local minimum of χ² along its segment
  // over ±mode_halfwidth_m) farther than exclusion_m — not the flank of the
  // best's own bowl, which on a smooth road rises only slowly.
  double rival = INFINITY;
  const auto nb = static_cast<std::ptrdiff_t>(std::ceil(o_.mode_halfwidth_m / o_.step_m));
  const auto nc = static_cast<std::ptrdiff_t>(cands.size());
  for (std::ptrdiff_t i = 0; i < nc; ++i) {
    const Cand& c = cands[static_cast<std::size_t>(i)];
    if (c.seg == best.seg && std::abs(c.s - best.s) <= o_.exclusion_m) continue;
    bool mode = true;
    for (std::ptrdiff_t q = std::max<std::ptrdiff_t>(0, i - nb); q <= std::min(nc - 1, i + nb) && mode; ++q)
      if (q != i && cands[static_cast<std::size_t>(q)].seg == c.seg && cands[static_cast<std::size_t>(q)].chi2 < c.chi2)
        mode = false;
    if (mode) rival = std::min(rival, c.chi2);
  }
  // χ² per block well above 1 says the mismatch is larger than the map's
  // model: the margin is judged on the likelihood scaled by it.
  const double per_block = best.chi2 / static_cast<double>(g.valid);
  const double scale = std::max(1.0, per_block);
  if (!((rival - best.chi2) / scale >= o_.min_delta_chi2 && per_block <= o_.max_chi2_per_block)) return std::nullopt;
  // The fix's width: where χ² stays within 4 (scaled) of its minimum is ±2σ;
  // never narrower than fix_sigma_m.
  double lo = best.s, hi = best.s;
  for (const Cand& c : cands)
    if (c.seg == best.seg && std::abs(c.s - best.s) <= o_.exclusion_m && c.chi2 <= best.chi2 + 4.0 * scale)
      lo = std::min(lo, c.s), hi = std::max(hi, c.s);
  return Found{best.seg, best.s, std::max(o_.fix_sigma_m, (hi - lo) / 4.0)};
}

}  // namespace terraloc
