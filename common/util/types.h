// Vector and matrix types of the numerical core.
//
// Every vector is sized at run time to the joint count n (1 <= n <= kMaxJoints) but stored inline:
// Eigen never touches the heap for these types, which is what keeps the per-step path free of
// allocation (tests/unit/no_alloc_test.cc checks it).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace rfdi {

inline constexpr int kMaxJoints = 7;

using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;

// Vector signum with sgn(0) = 0, as the seed uses it in eqs. (14) and (26).
inline double sgn(double x) { return (x > 0.0) - (x < 0.0); }

}  // namespace rfdi
