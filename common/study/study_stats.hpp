// Statistics of a finished study: per-point aggregates with confidence
// intervals, trend tests, the cost-versus-precision power law, and the
// "cheapest sensor that meets a required accuracy" answer.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "study/study_plan.hpp"

namespace terraloc {

/// One Monte Carlo run's scores (a row of runs.csv).
struct RunRecord {
  std::size_t point = 0;
  int repetition = 0;
  double mean_abs_error_m = 0, rms_error_m = 0, error_variance_m2 = 0, max_abs_error_m = 0;
  double final_abs_error_m = 0, pcrb_rms_m = 0, tracking_fraction = 0, distance_m = 0;
  int relocations = 0;
};

/// A mean over the repetitions with its two-sided confidence interval
/// (Student t, n − 1 degrees of freedom).
struct MeanCI {
  double mean = 0, lo = 0, hi = 0, sd = 0;
  int n = 0;
};
MeanCI mean_ci(const std::vector<double>& x, double confidence);
/// Two-sided Student-t quantile t_{(1+confidence)/2, dof} (Cornish–Fisher
/// expansion about the normal quantile; < 0.5 % error for dof ≥ 5).
double student_t_quantile(double confidence, int dof);

/// A run that ends more than this far from the truth lost the vehicle.
inline constexpr double kLostFinalErrorM = 50.0;

struct PointSummary {
  std::size_t point = 0;
  MeanCI mean_abs_error_m;   ///< the seed's "mean tracking error" (mean of each run's mean |e|), all runs
  MeanCI error_variance_m2;  ///< the seed's "variance of tracking error", all runs
  MeanCI tracked_mean_abs_error_m;   ///< the same over the runs that kept the vehicle
  MeanCI tracked_error_variance_m2;
  double pcrb_rms_m = 0;     ///< mean PCRB over the runs
  double lost_fraction = 0;  ///< runs whose final |error| exceeded kLostFinalErrorM
};

/// Aggregates every point that has runs; points without runs are skipped.
std::vector<PointSummary> summarize(const StudyPlan& plan, const std::vector<RunRecord>& runs, double confidence);

/// σ² = A · Cost^−B fitted by least squares in log–log; r is the correlation
/// coefficient of log σ² with log Cost (negative for a falling law; the seed
/// quotes |r| = 0.995).
struct PowerLaw {
  double A = 0, B = 0, r = 0;
  std::size_t n = 0;
};
Result<PowerLaw> fit_power_law(const std::vector<double>& cost, const std::vector<double>& variance);

/// Does y grow with x? `paired[level][rep]` holds the per-run values at
/// increasing x, repetitions paired by seed (common random numbers); NaN
/// marks a missing or excluded run (its pairs are skipped).
struct TrendTest {
  double spearman_rho = 0;     ///< rank correlation of the level means with x
  int pairs = 0;               ///< repetitions compared between the lowest and highest x
  int increases = 0;           ///< of those, how many increased
  double sign_test_p = 1;      ///< one-sided exact binomial p of that many increases
  double loglog_slope = 0;     ///< exponent p of mean(y) ∝ x^p
  double relative_change = 0;  ///< mean(y at highest x) / mean(y at lowest x) − 1
  bool increasing(double alpha = 0.05) const { return sign_test_p < alpha && spearman_rho > 0; }
};
TrendTest trend_test(const std::vector<double>& x, const std::vector<std::vector<double>>& paired);

struct Recommendation {
  bool found = false;
  std::string sensor;
  double price_usd = 0;
  double mean_error_upper_m = 0;  ///< upper confidence bound of its mean error
  /// Per grid B value: the largest grid N whose upper bound meets the target (NaN: none).
  std::vector<std::pair<double, double>> envelope_B_maxN;
};
/// The cheapest priced catalog sensor whose mean error's upper confidence
/// bound (all runs, lost ones included) is ≤ target, and the N/B envelope.
Recommendation recommend(const StudyPlan& plan, const std::vector<PointSummary>& summaries, double target_m);

}  // namespace terraloc
