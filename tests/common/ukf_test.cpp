// Property and negative tests of the generic UKF.
#include "filter/ukf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/random.hpp"

namespace terraloc {
namespace {

template <int R, int C>
Eigen::Matrix<double, R, C> random_matrix(Rng& rng, double scale) {
  Eigen::Matrix<double, R, C> m;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = scale * rng.normal();
  return m;
}

template <int N>
Eigen::Matrix<double, N, N> random_spd(Rng& rng, double scale) {
  const auto A = random_matrix<N, N>(rng, scale);
  return A * A.transpose() + scale * scale * 0.1 * Eigen::Matrix<double, N, N>::Identity();
}

TEST(Ukf, LinearGaussianModelEqualsKalmanFilter) {
  Rng rng(5);
  using Ukf3 = Ukf<3>;
  const Eigen::Matrix3d F = Eigen::Matrix3d::Identity() + random_matrix<3, 3>(rng, 0.1);
  const Eigen::Matrix<double, 2, 3> H = random_matrix<2, 3>(rng, 1.0);
  const Eigen::Matrix3d Q = random_spd<3>(rng, 0.05);
  const Eigen::Matrix2d R = random_spd<2>(rng, 0.3);
  Ukf3::State x = random_matrix<3, 1>(rng, 1.0);
  Eigen::Matrix3d P = random_spd<3>(rng, 1.0);
  Ukf3 ukf;
  ukf.reset(x, P);
  for (int k = 0; k < 100; ++k) {
    // Kalman filter reference.
    x = F * x;
    P = F * P * F.transpose() + Q;
    const Eigen::Vector2d z = random_matrix<2, 1>(rng, 1.0);
    const Eigen::Matrix2d S = H * P * H.transpose() + R;
    const Eigen::Matrix<double, 3, 2> K = P * H.transpose() * S.inverse();
    x = x + K * (z - H * x);
    P = (Eigen::Matrix3d::Identity() - K * H) * P;

    ASSERT_EQ(ukf.predict([&](const Ukf3::State& s) -> Ukf3::State { return F * s; }, Q), UkfStatus::kOk);
    ASSERT_EQ(ukf.update<2>([&](const Ukf3::State& s) -> Eigen::Vector2d { return H * s; }, z, R),
              UkfStatus::kOk);
    ASSERT_LT((ukf.state() - x).norm(), 1e-9 * (1.0 + x.norm())) << "step " << k;
    ASSERT_LT((ukf.covariance() - P).norm(), 1e-9 * (1.0 + P.norm())) << "step " << k;
  }
}

TEST(Ukf, CovarianceStaysSymmetricPositiveDefiniteOverManyRandomUpdates) {
  Rng rng(17);
  using Ukf2 = Ukf<2>;
  Ukf2 ukf;
  ukf.reset(Ukf2::State(0.0, 1.0), Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d Q = Eigen::Vector2d(1e-4, 1e-3).asDiagonal();
  auto f = [](const Ukf2::State& s) -> Ukf2::State { return {s(0) + 0.01 * s(1), s(1)}; };
  int checked = 0;
  for (int k = 0; k < 100000; ++k) {
    ASSERT_TRUE(accepted(ukf.predict(f, Q)));
    const double amp = rng.uniform(0.1, 3.0), freq = rng.uniform(0.1, 5.0);
    auto h = [&](const Ukf2::State& s) -> Eigen::Matrix<double, 1, 1> {
      return Eigen::Matrix<double, 1, 1>(amp * std::sin(freq * s(0)));
    };
    const Eigen::Matrix<double, 1, 1> z(rng.normal(0.0, amp));
    const Eigen::Matrix<double, 1, 1> R(rng.uniform(1e-4, 1.0));
    const UkfStatus st = ukf.update<1>(h, z, R);
    ASSERT_TRUE(accepted(st) || st == UkfStatus::kGated) << to_string(st);
    const auto& P = ukf.covariance();
    ASSERT_EQ(P(0, 1), P(1, 0));
    if (k % 100 == 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(P);
      ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "step " << k;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 1000);
}

TEST(Ukf, NonFiniteMeasurementIsRejectedAndStateUntouched) {
  Ukf<2> ukf;
  ukf.reset(Eigen::Vector2d(1.0, 2.0), Eigen::Matrix2d::Identity());
  auto h = [](const Eigen::Vector2d& s) { return Eigen::Matrix<double, 1, 1>(s(0)); };
  for (double bad : {NAN, INFINITY, -INFINITY}) {
    EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(bad), Eigen::Matrix<double, 1, 1>(1.0)),
              UkfStatus::kInvalidInput);
    EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(0.0), Eigen::Matrix<double, 1, 1>(bad)),
              UkfStatus::kInvalidInput);
  }
  EXPECT_EQ(ukf.state(), Eigen::Vector2d(1.0, 2.0));
  EXPECT_EQ(ukf.covariance(), Eigen::Matrix2d::Identity());
}

TEST(Ukf, ModelProducingNaNLeavesStateUntouched) {
  Ukf<2> ukf;
  ukf.reset(Eigen::Vector2d(1.0, 2.0), Eigen::Matrix2d::Identity());
  EXPECT_EQ(ukf.predict([](const Eigen::Vector2d&) { return Eigen::Vector2d(NAN, 0.0); },
                        Eigen::Matrix2d::Identity()),
            UkfStatus::kNonFinite);
  EXPECT_EQ(ukf.state(), Eigen::Vector2d(1.0, 2.0));
}

TEST(Ukf, GateRejectsOutlierAndReportsNis) {
  Ukf<2> ukf;
  ukf.reset(Eigen::Vector2d(0.0, 0.0), Eigen::Matrix2d::Identity());
  auto h = [](const Eigen::Vector2d& s) { return Eigen::Matrix<double, 1, 1>(s(0)); };
  Ukf<2>::Innovation<1> inn;
  EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(100.0), Eigen::Matrix<double, 1, 1>(1.0), 9.0, &inn),
            UkfStatus::kGated);
  EXPECT_NEAR(inn.nis, 100.0 * 100.0 / 2.0, 1e-9);  // S = P + R = 2
  EXPECT_EQ(ukf.state(), Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(1.0), Eigen::Matrix<double, 1, 1>(1.0), 9.0, &inn),
            UkfStatus::kOk);
  EXPECT_NEAR(ukf.state()(0), 0.5, 1e-12);
}

TEST(Ukf, IndefiniteCovarianceIsRepairedWithJitterOrReportedAsFailure) {
  Ukf<2> ukf;
  Eigen::Matrix2d P;
  P << 1.0, 1.0, 1.0, 1.0;  // singular: Cholesky of a PSD-but-singular matrix
  ukf.reset(Eigen::Vector2d::Zero(), P - 1e-12 * Eigen::Matrix2d::Identity());
  const auto st = ukf.predict([](const Eigen::Vector2d& s) { return s; }, Eigen::Matrix2d::Zero());
  EXPECT_EQ(st, UkfStatus::kCovarianceRepaired);
  Ukf<2> broken;
  broken.reset(Eigen::Vector2d::Zero(), -Eigen::Matrix2d::Identity());
  EXPECT_EQ(broken.predict([](const Eigen::Vector2d& s) { return s; }, Eigen::Matrix2d::Zero()),
            UkfStatus::kCholeskyFailed);
  EXPECT_EQ(broken.state(), Eigen::Vector2d::Zero());
}

TEST(Ukf, FailedOrGatedStepLeavesAnUnrepairedCovarianceUntouched) {
  // The jitter that repairs P is part of a step: a gated update, or a model
  // producing NaN, leaves both the state and the covariance as they were.
  Eigen::Matrix2d P;
  P << 1.0, 1.0, 1.0, 1.0;
  const Eigen::Matrix2d P_bad = P - 1e-12 * Eigen::Matrix2d::Identity();
  Ukf<2> ukf;
  ukf.reset(Eigen::Vector2d::Zero(), P_bad);
  const Eigen::Matrix2d before = ukf.covariance();
  const auto h = [](const Eigen::Vector2d& s) { return Eigen::Matrix<double, 1, 1>(s(0)); };
  EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(1e6), Eigen::Matrix<double, 1, 1>(1.0), 9.0),
            UkfStatus::kGated);
  EXPECT_EQ(ukf.covariance(), before);
  EXPECT_EQ(ukf.predict([](const Eigen::Vector2d&) { return Eigen::Vector2d(NAN, 0.0); }, Eigen::Matrix2d::Zero()),
            UkfStatus::kNonFinite);
  EXPECT_EQ(ukf.covariance(), before);
  EXPECT_EQ(ukf.state(), Eigen::Vector2d::Zero());
  // A successful step commits the repaired covariance's update.
  EXPECT_EQ(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(0.5), Eigen::Matrix<double, 1, 1>(1.0), 9.0),
            UkfStatus::kCovarianceRepaired);
  EXPECT_NE(ukf.covariance(), before);
}

TEST(UkfOptions, ValidatesFields) {
  std::string why;
  EXPECT_TRUE(UkfOptions{}.IsValid());
  why = (UkfOptions{0.0, 2.0, 0.0, 1e-9}).IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("alpha"), std::string::npos);
  EXPECT_FALSE((UkfOptions{1.0, -1.0, 0.0, 1e-9}).IsValid());
  EXPECT_FALSE((UkfOptions{1.0, 2.0, NAN, 1e-9}).IsValid());
}

}  // namespace
}  // namespace terraloc
