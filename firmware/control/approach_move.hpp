#pragma once
// The approach move: before a contour begins, the machine goes from where it is (q_from) to the
// contour's start pose (q_to, the inverse kinematics of its first point) by a joint-space quintic
// (JointReference: zero speed and acceleration at both ends). Pure (no I/O, no clock, no heap, no
// exceptions).
//
// Its duration, so that no joint passes kApproachSpeedFraction of its speed limit:
//   T = max(kApproachMinTime, max_i (15/8) |q_to,i - q_from,i| / (kApproachSpeedFraction limits.joint_speed_limit_i))
// (15/8 is the peak of the quintic's h'(s)), rounded up to a whole number of `period`.
//
// The move is then checked on the grid s = k / kApproachSamples, k = 0..N, of the quintic
// (t = t_start + s T), in order of k; each sample q_k must pass, in this order, and the first that
// fails ends the check:
//   kJointRange     each q_k,i strictly inside allowed_joint_range (the stroke-limited range less
//                   limits.joint_margin): q_from is sample 0; sample N is the reference's end,
//                   q_from + (q_to - q_from), which may lie a rounding (an ulp) from q_to
//   kOutsideTipBox  the tip (forward kinematics x, y) inside limits.tip_box_x, tip_box_y (bounds included)
// Before any sample: kNonFinite, an input (q_from, q_to, t_start, period) not finite, a period not
// above zero, or a duration that is not finite (a speed limit of zero).
//
// Cost: kApproachSamples + 1 forward kinematics and quintic evaluations (the model's link chain
// each); no allocation. Runs on the model's thread (the model caches its last link chain).
#include <cstddef>
#include <cstdint>

#include "firmware/control/joint_reference.hpp"
#include "firmware/model/excavator_model.hpp"
#include "firmware/model/types.hpp"
#include "machine_params/machine_params.hpp"

namespace exc {

enum class ApproachProblem : std::uint8_t { kNone, kNonFinite, kJointRange, kOutsideTipBox };

struct ApproachPlan {
  JointReference reference;  // the quintic from q_from to q_to starting at t_start (kNonFinite: the default)
  double move_time = 0;      // s, a whole number of periods (kNonFinite: 0)
  ApproachProblem problem = ApproachProblem::kNone;
  int joint = -1;            // kJointRange: the joint not inside its range
  std::size_t sample = 0;    // k of the offending sample (kNone: of the last one, kApproachSamples)
  bool ok() const noexcept { return problem == ApproachProblem::kNone; }
};

inline constexpr double kApproachSpeedFraction = 0.5;  // peak joint speed as a share of limits.joint_speed_limit
inline constexpr double kApproachMinTime = 0.5;        // s
inline constexpr std::size_t kApproachSamples = 100;   // N: intervals of the check grid

// Plans the move from q_from to q_to starting at t_start (s) and checks it; period in s.
ApproachPlan plan_approach(const ExcavatorModel& model, const LimitParams& limits, const Vec3& q_from,
                           const Vec3& q_to, double t_start, double period) noexcept;

}  // namespace exc
