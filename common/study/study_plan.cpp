// Construction of the study plan.
#include "study/study_plan.hpp"

#include <cmath>
#include <fmt/format.h>

#include "core/random.hpp"

namespace terraloc {

Status StudyOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  for (double n : N_values)
    if (!(n > 0) || !std::isfinite(n)) return fail("grid N values must be finite and > 0");
  for (double b : B_values)
    if (!(b >= 0) || !std::isfinite(b)) return fail("grid B values must be finite and >= 0");
  if (!(Tc_s > 0)) return fail("Tc must be > 0");
  if (repetitions < 2) return fail("repetitions must be >= 2 (confidence intervals need two runs)");
  if (!(drive_s >= 10)) return fail("drive length must be >= 10 s");
  if (!(stop_probability >= 0 && stop_probability <= 1)) return fail("stop probability must be in [0, 1]");
  if (N_values.empty() && sensors.empty()) return fail("nothing to run: empty grid and no sensors");
  return Status::Ok();
}

std::uint64_t StudyPlan::run_seed(int repetition) const {
  return Rng::stream(options.seed, static_cast<std::uint64_t>(repetition)).next_u64();
}

std::string StudyPlan::fingerprint() const {
  std::string s = fmt::format("v2|{}|{}|{}|{}|{}|{}|{}", options.repetitions, options.drive_s, options.seed,
                              to_string(options.mode), options.bias_state, options.Tc_s, options.stop_probability);
  // iso, the road of every study before the choice existed, adds nothing:
  // those studies still resume.
  if (options.road != RoadMismatch::kIsoRoughness) s += fmt::format("|road={}", to_string(options.road));
  for (const auto& p : points)
    s += fmt::format("|{}:{:.6g}:{:.6g}:{:.6g}", p.label, p.gyro.N_deg_per_sqrt_s, p.gyro.B_deg_per_s, p.gyro.Tc_s);
  // FNV-1a, printed in hex: short enough for a file header.
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return fmt::format("{:016x}", h);
}

Result<StudyPlan> make_study_plan(const StudyOptions& opts, const SensorCatalog& catalog) {
  if (const Status st = opts.IsValid(); !st) return Error{"study options: " + st.error()};
  StudyPlan plan;
  plan.options = opts;
  for (double b : opts.B_values)
    for (double n : opts.N_values) {
      StudyPoint p;
      p.kind = "grid";
      p.label = fmt::format("N={:g},B={:g}", n, b);
      p.gyro = {n, b, opts.Tc_s, 0.0, 0.0};
      plan.points.push_back(p);
    }
  for (const auto& name : opts.sensors) {
    const SensorProfile* sp = catalog.find(name);
    if (sp == nullptr) return Error{"study: unknown sensor '" + name + "'; known: " + catalog.names()};
    StudyPoint p;
    p.kind = "sensor";
    p.label = sp->name;
    p.gyro = sp->gyro;
    p.price_usd = sp->price_usd.value_or(0.0);
    plan.points.push_back(p);
  }
  return plan;
}

}  // namespace terraloc
