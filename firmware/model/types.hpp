#pragma once
// Fixed-size Eigen types used throughout firmware/: no dynamic sizes, no heap.
#include <Eigen/Core>

namespace exc {
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Vec2 = Eigen::Matrix<double, 2, 1>;
}  // namespace exc
