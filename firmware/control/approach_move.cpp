#include "firmware/control/approach_move.hpp"

#include <cmath>

#include "firmware/contouring/contour_check.hpp"

namespace exc {

namespace {

// The quintic's joint speed is h'(s) dq / T, and h'(s) = 30 s^2 (1 - s)^2 peaks at s = 1/2 at
// 15/8: the shortest T that keeps each joint within its share of the limit, and never below the minimum.
double approach_time(const LimitParams& limits, const Vec3& q_from, const Vec3& q_to) noexcept {
  double t = kApproachMinTime;
  for (int i = 0; i < 3; ++i) {
    const double speed = kApproachSpeedFraction * limits.joint_speed_limit[static_cast<std::size_t>(i)];
    t = std::fmax(t, (15.0 / 8.0) * std::abs(q_to[i] - q_from[i]) / speed);
  }
  return t;
}

// The smallest whole number of periods n with n period >= t, in floating point as the loop counts
// time: a move that ends on a period boundary, never shorter than asked (ceil alone may give one more).
double whole_periods_at_least(double t, double period) noexcept {
  double n = std::ceil(t / period);
  if (n > 1.0 && (n - 1.0) * period >= t) n -= 1.0;
  return n * period;
}

bool all_finite(const Vec3& v) noexcept { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

}  // namespace

ApproachPlan plan_approach(const ExcavatorModel& model, const LimitParams& limits, const Vec3& q_from,
                           const Vec3& q_to, double t_start, double period) noexcept {
  ApproachPlan plan;
  if (!all_finite(q_from) || !all_finite(q_to) || !std::isfinite(t_start) || !std::isfinite(period) ||
      !(period > 0.0)) {
    plan.problem = ApproachProblem::kNonFinite;
    return plan;
  }
  const double move_time = whole_periods_at_least(approach_time(limits, q_from, q_to), period);
  if (!std::isfinite(move_time)) {
    plan.problem = ApproachProblem::kNonFinite;
    return plan;
  }
  plan.move_time = move_time;
  plan.reference = JointReference(q_from, q_to, t_start, move_time);

  const JointRange range = allowed_joint_range(model, limits);
  for (std::size_t k = 0; k <= kApproachSamples; ++k) {
    plan.sample = k;
    const double s = static_cast<double>(k) / static_cast<double>(kApproachSamples);
    const Vec3 q = plan.reference.at(t_start + s * move_time).q;
    if (const int i = joint_outside_range(q, range); i >= 0) {
      plan.problem = ApproachProblem::kJointRange;
      plan.joint = i;
      return plan;
    }
    if (!tip_inside_box(model.forward_kinematics(q), limits)) {
      plan.problem = ApproachProblem::kOutsideTipBox;
      return plan;
    }
  }
  return plan;
}

}  // namespace exc
