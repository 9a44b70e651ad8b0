#pragma once
// Task coordinate frame of a straight contour, paper eq. 15 (EQUATIONS.md):
//   eps = T e,  e = r_d - r,  T = [[-sin th, cos th, 0], [cos th, sin th, 0], [0, 0, 1]]
// eps = (eps_n, eps_t, eps_phi): normal (contouring), tangential and orientation error.
// T is its own inverse.
#include <cmath>

#include "types.hpp"

namespace exc {

// Eq. 15: T from the contour's slope angle theta (rad).
inline Mat3 task_transform(double theta) noexcept {
  const double s = std::sin(theta), c = std::cos(theta);
  Mat3 T;
  T << -s, c, 0.0,  //
      c, s, 0.0,    //
      0.0, 0.0, 1.0;
  return T;
}

// Eq. 15: eps = T (r_d - r).
inline Vec3 task_errors(const Mat3& T, const Vec3& r_d, const Vec3& r) noexcept { return T * (r_d - r); }

// eps' = T (r_d' - J q'_hat): the error rate from the estimated joint velocities.
inline Vec3 task_error_rates(const Mat3& T, const Vec3& rd_dot, const Mat3& J, const Vec3& qd_hat) noexcept {
  return T * (rd_dot - J * qd_hat);
}

}  // namespace exc
