// Proves a fixed-size UKF predict+update never touches the heap.
// eigen_assert is compiled out under NDEBUG (release test builds); route it to
// an exception so the no-malloc check is live in every build type.
#include <stdexcept>
#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x) \
  do {                  \
    if (!(x)) throw std::runtime_error("Eigen assertion failed: " #x); \
  } while (false)
#include <gtest/gtest.h>

#include <cmath>

#include "filter/ukf.hpp"

namespace terraloc {
namespace {

TEST(UkfNoMalloc, PredictAndUpdateOnFixedSizeTypesDoNotAllocate) {
  using Ukf3 = Ukf<3>;
  Ukf3 ukf;
  ukf.reset(Ukf3::State(10.0, 20.0, 0.0), Eigen::Vector3d(4.0, 1.0, 1e-4).asDiagonal());
  const Eigen::Matrix3d Q = Eigen::Vector3d(1e-6, 1e-3, 1e-9).asDiagonal();
  auto f = [](const Ukf3::State& s) -> Ukf3::State { return {s(0) + 0.01 * s(1), s(1), s(2)}; };
  auto h = [](const Ukf3::State& s) { return Eigen::Matrix<double, 1, 1>(std::sin(0.3 * s(0)) + s(2)); };
  Eigen::internal::set_is_malloc_allowed(false);
  // The guard is live: a dynamic allocation here throws.
  EXPECT_THROW(Eigen::VectorXd(16).setZero(), std::runtime_error);
  for (int k = 0; k < 1000; ++k) {
    (void)ukf.predict(f, Q);
    (void)ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(0.1), Eigen::Matrix<double, 1, 1>(0.01), 25.0);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(ukf.state().allFinite());
}

}  // namespace
}  // namespace terraloc
