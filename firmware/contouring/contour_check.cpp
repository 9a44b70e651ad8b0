#include "firmware/contouring/contour_check.hpp"

#include <cmath>

#include <Eigen/LU>

namespace exc {

JointRange allowed_joint_range(const ExcavatorModel& model, const LimitParams& limits) noexcept {
  JointRange r;
  const Vec3 lo = model.joint_lower_limits(), hi = model.joint_upper_limits();
  for (int i = 0; i < 3; ++i) {
    r.lower[i] = lo[i] + limits.joint_margin;
    r.upper[i] = hi[i] - limits.joint_margin;
  }
  return r;
}

int joint_outside_range(const Vec3& q, const JointRange& range) noexcept {
  for (int i = 0; i < 3; ++i)
    if (!(q[i] > range.lower[i] && q[i] < range.upper[i])) return i;
  return -1;
}

bool tip_inside_box(const Vec3& r, const LimitParams& limits) noexcept {
  return !(r.x() < limits.tip_box_x[0] || r.x() > limits.tip_box_x[1] || r.y() < limits.tip_box_y[0] ||
           r.y() > limits.tip_box_y[1]);
}

bool path_corner_within_limit(double radius_m, const LimitParams& limits) noexcept {
  return !(1.0 / radius_m > limits.max_path_curvature);
}

ContourChecker::ContourChecker(const ExcavatorModel& model, const LimitParams& limits) noexcept
    : model_(model), limits_(limits), range_(allowed_joint_range(model, limits)) {}

void ContourChecker::start(const Contour& contour) noexcept {
  contour_ = contour;
  samples_ = contour.kind == ContourKind::kPath ? kPathSamples : kLineSamples;
  next_ = 0;
  started_ = true;
  done_ = false;
  result_ = ContourCheckResult{};
}

bool ContourChecker::step(std::size_t max_samples) noexcept {
  if (!started_ || done_) return done_;
  for (std::size_t n = 0; n < max_samples && next_ <= samples_; ++n)
    if (!check_sample(next_++)) return done_ = true;
  done_ = next_ > samples_;
  return done_;
}

bool ContourChecker::check_sample(std::size_t k) noexcept {
  const double t0 = contour_.motion_start(), t1 = contour_.motion_end();
  const double t = t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(samples_);
  const ContourSample ref = contour_.at(t);
  ContourCheckResult& res = result_;
  res.sample = k;
  res.t = t;
  res.r = ref.r;
  const Vec3& r = ref.r;
  if (!tip_inside_box(r, limits_)) {
    res.problem = ContourProblem::kOutsideTipBox;
    return false;
  }
  const std::optional<Vec3> q = model_.inverse_kinematics(r);
  if (!q) {
    res.problem = ContourProblem::kOutOfReach;
    return false;
  }
  if (const int i = joint_outside_range(*q, range_); i >= 0) {
    // Not strictly inside: below the lower end (or NaN), else above the upper one.
    res.problem = ContourProblem::kJointRange;
    res.joint = i;
    res.value = (*q)[i];
    res.limit = (*q)[i] > range_.lower[i] ? range_.upper[i] : range_.lower[i];
    return false;
  }
  if (contour_.kind == ContourKind::kPath) {
    // r' = J q': the joint speeds the path asks for at this point.
    const Vec3 qd = model_.jacobian(*q).inverse() * ref.r_dot;
    int over = -1;
    for (int i = 0; i < 3; ++i)
      if (std::abs(qd[i]) > limits_.joint_speed_limit[static_cast<std::size_t>(i)]) over = i;
    if (over >= 0) {
      res.problem = ContourProblem::kJointSpeed;
      res.joint = over;
      res.value = qd[over];
      res.limit = limits_.joint_speed_limit[static_cast<std::size_t>(over)];
      return false;
    }
  }
  if (k == 0) res.start_q = *q;
  return true;
}

ContourCheckResult check_contour(const ExcavatorModel& model, const LimitParams& limits, const Contour& contour) noexcept {
  ContourChecker c(model, limits);
  c.start(contour);
  c.step(ContourChecker::kPathSamples + 1);
  return c.result();
}

}  // namespace exc
