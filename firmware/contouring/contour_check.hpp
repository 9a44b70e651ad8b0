#pragma once
// Whether the machine can follow a contour: the checks a contour must pass before a contouring
// controller may run it. The scenario loader refuses a file with them; the ECU is to run the same
// on a contour it receives over the bus. Pure (no I/O, no clock, no heap, no exceptions).
//
// The contour is sampled on the grid t_k = t0 + (t1 - t0) k / N, k = 0..N, over its motion
// [t0, t1] (N = kLineSamples for a line, kPathSamples for a path), in order of k; each sample
// r_k = (x, y, phi) must pass, in this order, and the first that fails ends the check:
//   kOutsideTipBox  x, y inside limits.tip_box_x, tip_box_y (bounds included)
//   kOutOfReach     the inverse kinematics has a solution q_k (ExcavatorModel's branch)
//   kJointRange     each q_k,i strictly inside the stroke-limited range less limits.joint_margin
//   kJointSpeed     a path only: each |(J(q_k)^-1 r_k')_i| <= limits.joint_speed_limit_i (the
//                   highest-numbered joint over its limit is reported)
// A path's corners are checked apart, from the radius it is built with (path_corner_within_limit).
//
// Cost: one sample is one Contour::at (a path: a 6-step search and, on a clothoid, a 10-point
// quadrature), one inverse kinematics (acos, 2 atan2, sin, cos) and, on a path, the Jacobian (the
// model's link chain) and a 3x3 inverse. On the development host (BM_ContourCheck_Line, _Path)
// 0.15 us a line sample, 0.35 us a path sample: a whole path (2001 samples) is 0.7 ms, most of a
// 1 kHz period, so the loop checks it over many: step(n) costs n samples (step(50): about 18 us).
#include <cstddef>
#include <cstdint>

#include "firmware/contouring/contour.hpp"
#include "firmware/model/excavator_model.hpp"
#include "firmware/model/types.hpp"
#include "machine_params/machine_params.hpp"

namespace exc {

enum class ContourProblem : std::uint8_t { kNone, kOutsideTipBox, kOutOfReach, kJointRange, kJointSpeed };

struct ContourCheckResult {
  ContourProblem problem = ContourProblem::kNone;
  std::size_t sample = 0;       // k of the offending sample (kNone: of the last one checked)
  double t = 0;                 // s, its contour time t_k
  Vec3 r = Vec3::Zero();        // the sample (x, y, phi)
  int joint = -1;               // the joint concerned (kJointRange, kJointSpeed)
  double value = 0, limit = 0;  // kJointRange: the angle and the range end it is not inside (rad);
                                // kJointSpeed: the joint speed (signed) and its limit (rad/s)
  Vec3 start_q = Vec3::Zero();  // IK of sample 0 (the pose the contour starts from), once sample 0 passed
  bool ok() const noexcept { return problem == ContourProblem::kNone; }
};

// Where a contour's joints must stay: the stroke-limited range less limits.joint_margin at each end.
struct JointRange {
  Vec3 lower = Vec3::Zero(), upper = Vec3::Zero();  // rad
};
JointRange allowed_joint_range(const ExcavatorModel& model, const LimitParams& limits) noexcept;
// The first joint not strictly inside the range (a NaN angle is not), or -1.
int joint_outside_range(const Vec3& q, const JointRange& range) noexcept;
// Whether the tip r = (x, y, phi) is inside limits.tip_box_x, tip_box_y, bounds included. A NaN
// coordinate is not outside: the checks after this one refuse it (reach, joint range).
bool tip_inside_box(const Vec3& r, const LimitParams& limits) noexcept;

// A path's corners: an arc of radius_m (m) turns at curvature 1 / radius_m, at most limits.max_path_curvature.
bool path_corner_within_limit(double radius_m, const LimitParams& limits) noexcept;

// The check in steps, for a loop with a time budget: start() it on a contour, then step() it each
// period until done(). The result is the same whatever the steps. Holds the model by reference
// (as the controllers do): it runs on the model's thread.
class ContourChecker {
 public:
  static constexpr std::size_t kLineSamples = 200, kPathSamples = 2000;  // N: intervals of the grid

  ContourChecker(const ExcavatorModel& model, const LimitParams& limits) noexcept;

  // Starts a check of `contour` (copied, 4.5 KB: it is a value type), dropping one under way.
  void start(const Contour& contour) noexcept;
  // Checks up to max_samples more samples; true when the check is finished (a problem ends it).
  // Before the first start() there is nothing to check: false.
  bool step(std::size_t max_samples) noexcept;
  bool done() const noexcept { return done_; }
  // The finding: meaningful once done(); before, the problem is kNone and start_q may be set.
  const ContourCheckResult& result() const noexcept { return result_; }
  std::size_t samples_checked() const noexcept { return next_; }  // the offending one included

 private:
  bool check_sample(std::size_t k) noexcept;  // false: a problem, recorded in result_

  const ExcavatorModel& model_;
  LimitParams limits_;
  JointRange range_;
  Contour contour_;
  std::size_t samples_ = 0;  // N of the contour under check
  std::size_t next_ = 0;     // the next k
  bool started_ = false, done_ = false;
  ContourCheckResult result_;
};

// The whole check at once (start-up code, the scenario loader).
ContourCheckResult check_contour(const ExcavatorModel& model, const LimitParams& limits, const Contour& contour) noexcept;

}  // namespace exc
