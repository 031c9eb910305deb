// Generic Unscented Kalman Filter over fixed-size Eigen types (scaled sigma
// points, Julier & Uhlmann; Wan & van der Merwe 2000). Never asserts: every
// step returns a UkfStatus and leaves the state untouched on failure.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <string>

#include "core/status.hpp"

namespace terraloc {

/// Sigma-point scaling. λ = α²(n+κ) − n; sigma points x ± √(n+λ)·cols(√P).
struct UkfOptions {
  double alpha = 1.0;   ///< spread (0 < α ≤ 1); 1 keeps points at the real spread
  double beta = 2.0;    ///< prior-distribution term (2 is optimal for Gaussians)
  double kappa = -1.0;  ///< secondary scaling; < 0 means "3 − n" (Julier's choice)
  /// Relative jitter added to the diagonal when Cholesky fails (retried up to
  /// 6 times, ×10 each); the step then reports kCovarianceRepaired.
  double jitter = 1e-9;

  Status IsValid() const {
    auto fail = [](const std::string& m) { return Status(Error{m}); };
    if (!(alpha > 0.0 && alpha <= 1.0)) return fail("alpha must be in (0, 1]");
    if (!std::isfinite(beta) || beta < 0.0) return fail("beta must be finite and >= 0");
    if (!std::isfinite(kappa)) return fail("kappa must be finite");
    if (!(jitter > 0.0) || !std::isfinite(jitter)) return fail("jitter must be finite and > 0");
    return Status::Ok();
  }
};

enum class UkfStatus {
  kOk,
  kCovarianceRepaired,  ///< Cholesky failed once; jitter restored positive definiteness
  kInvalidInput,        ///< NaN/Inf in measurement, noise or dt <= 0: nothing changed
  kCholeskyFailed,      ///< covariance not repairable: nothing changed
  kNonFinite,           ///< the model produced NaN/Inf: nothing changed
  kGated,               ///< innovation failed the NIS gate: measurement rejected
};

inline const char* to_string(UkfStatus s) {
  switch (s) {
    case UkfStatus::kOk: return "ok";
    case UkfStatus::kCovarianceRepaired: return "covariance_repaired";
    case UkfStatus::kInvalidInput: return "invalid_input";
    case UkfStatus::kCholeskyFailed: return "cholesky_failed";
    case UkfStatus::kNonFinite: return "non_finite";
    case UkfStatus::kGated: return "gated";
  }
  return "?";
}
inline bool accepted(UkfStatus s) { return s == UkfStatus::kOk || s == UkfStatus::kCovarianceRepaired; }

template <int NX>
class Ukf {
  static_assert(NX >= 1, "state dimension must be positive");

 public:
  static constexpr int kSigma = 2 * NX + 1;
  using State = Eigen::Matrix<double, NX, 1>;
  using Cov = Eigen::Matrix<double, NX, NX>;
  using Sigmas = Eigen::Matrix<double, NX, kSigma>;

  explicit Ukf(const UkfOptions& o = {}) : opts_(o) {
    const double n = NX;
    const double kappa = o.kappa < 0 ? 3.0 - n : o.kappa;
    const double lambda = o.alpha * o.alpha * (n + kappa) - n;
    gamma_ = std::sqrt(n + lambda);
    wm_.setConstant(1.0 / (2.0 * (n + lambda)));
    wc_ = wm_;
    wm_(0) = lambda / (n + lambda);
    wc_(0) = wm_(0) + (1.0 - o.alpha * o.alpha + o.beta);
    x_.setZero();
    P_.setIdentity();
  }

  void reset(const State& x, const Cov& P) { x_ = x; P_ = 0.5 * (P + P.transpose()); }
  const State& state() const { return x_; }
  const Cov& covariance() const { return P_; }
  State& mutable_state() { return x_; }

  /// Time update x ← f(x), P ← Σ wc (χ−x̄)(χ−x̄)ᵀ + Q.  f: State(const State&).
  template <typename F>
  UkfStatus predict(F&& f, const Cov& Q) {
    if (!Q.allFinite()) return UkfStatus::kInvalidInput;
    Sigmas chi;
    Cov P0;
    const UkfStatus st = sigma_points(&chi, &P0);
    if (!accepted(st)) return st;
    for (int i = 0; i < kSigma; ++i) chi.col(i) = f(State(chi.col(i)));
    const State xm = chi * wm_;
    Cov P = Q;
    for (int i = 0; i < kSigma; ++i) {
      const State d = chi.col(i) - xm;
      P.noalias() += wc_(i) * d * d.transpose();
    }
    if (!xm.allFinite() || !P.allFinite()) return UkfStatus::kNonFinite;
    x_ = xm;
    P_ = 0.5 * (P + P.transpose());
    return st;
  }

  /// Innovation statistics of the last update() call.
  template <int NZ>
  struct Innovation {
    Eigen::Matrix<double, NZ, 1> y = Eigen::Matrix<double, NZ, 1>::Zero();     ///< z − ẑ
    Eigen::Matrix<double, NZ, NZ> S = Eigen::Matrix<double, NZ, NZ>::Identity();  ///< innovation covariance
    double nis = 0.0;                    ///< yᵀ S⁻¹ y
  };

  /// Measurement update with z = h(x) + r, r ~ N(0, R). When `gate` > 0 a
  /// measurement whose NIS exceeds it is rejected (kGated; state untouched).
  /// h: Eigen::Matrix<double,NZ,1>(const State&). `innov` (optional) receives
  /// the innovation even when gated.
  template <int NZ, typename H>
  UkfStatus update(H&& h, const Eigen::Matrix<double, NZ, 1>& z, const Eigen::Matrix<double, NZ, NZ>& R,
                   double gate = 0.0, Innovation<NZ>* innov = nullptr) {
    using Z = Eigen::Matrix<double, NZ, 1>;
    if (!z.allFinite() || !R.allFinite()) return UkfStatus::kInvalidInput;
    Sigmas chi;
    Cov P0;  // P_, or its repaired copy: committed only with a successful step
    const UkfStatus st = sigma_points(&chi, &P0);
    if (!accepted(st)) return st;
    Eigen::Matrix<double, NZ, kSigma> zs;
    for (int i = 0; i < kSigma; ++i) zs.col(i) = h(State(chi.col(i)));
    const Z zm = zs * wm_;
    Eigen::Matrix<double, NZ, NZ> S = R;
    Eigen::Matrix<double, NX, NZ> C = Eigen::Matrix<double, NX, NZ>::Zero();
    for (int i = 0; i < kSigma; ++i) {
      const Z dz = zs.col(i) - zm;
      const State dx = chi.col(i) - x_;
      S.noalias() += wc_(i) * dz * dz.transpose();
      C.noalias() += wc_(i) * dx * dz.transpose();
    }
    if (!zm.allFinite() || !S.allFinite()) return UkfStatus::kNonFinite;
    Eigen::LLT<Eigen::Matrix<double, NZ, NZ>> sllt(S);
    if (sllt.info() != Eigen::Success) return UkfStatus::kCholeskyFailed;
    const Z y = z - zm;
    const double nis = y.dot(sllt.solve(y));
    if (innov != nullptr) *innov = {y, S, nis};
    if (gate > 0.0 && nis > gate) return UkfStatus::kGated;
    const Eigen::Matrix<double, NX, NZ> K = sllt.solve(C.transpose()).transpose();
    const State x = x_ + K * y;
    const Cov Pu = P0 - K * S * K.transpose();
    const Cov P = 0.5 * (Pu + Pu.transpose());
    if (!x.allFinite() || !P.allFinite()) return UkfStatus::kNonFinite;
    x_ = x;
    P_ = P;
    return st;
  }

 private:
  /// χ0 = x, χi = x ± γ·Lᵢ with P = L Lᵀ. When P is not positive definite a
  /// copy with diagonal jitter is used (`*P` receives the covariance the
  /// points were drawn from); P_ itself changes only when the step succeeds.
  UkfStatus sigma_points(Sigmas* chi, Cov* P) {
    *P = P_;
    Eigen::LLT<Cov> llt(P_);
    UkfStatus st = UkfStatus::kOk;
    if (llt.info() != Eigen::Success) {
      const double scale = std::max(P_.diagonal().cwiseAbs().maxCoeff(), 1e-300);
      double eps = opts_.jitter * scale;
      bool repaired = false;
      for (int k = 0; k < 6 && !repaired; ++k, eps *= 10.0) {
        const Cov Pj = P_ + eps * Cov::Identity();
        llt.compute(Pj);
        repaired = llt.info() == Eigen::Success;
        if (repaired) *P = Pj;
      }
      if (!repaired) return UkfStatus::kCholeskyFailed;
      st = UkfStatus::kCovarianceRepaired;
    }
    const Cov L = llt.matrixL();
    chi->col(0) = x_;
    for (int i = 0; i < NX; ++i) {
      chi->col(1 + i) = x_ + gamma_ * L.col(i);
      chi->col(1 + NX + i) = x_ - gamma_ * L.col(i);
    }
    return st;
  }

  UkfOptions opts_;
  double gamma_ = 0.0;
  Eigen::Matrix<double, kSigma, 1> wm_, wc_;
  State x_;
  Cov P_;
};

}  // namespace terraloc
