// The approach move (firmware/control/approach_move.hpp) against independent expectations: the
// peak joint speeds from finite differences of the planned reference, the ends from the reference
// itself, the tip's dip below the box and the joint that leaves its range from the forward
// kinematics of the quintic written here again; a plan allocates nothing. On the real machine file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

#include "firmware/control/approach_move.hpp"
#include "firmware/contouring/contour_check.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "tests/support/allocation_counter.hpp"

namespace {

using exc::kRadPerDeg;

using exc::ApproachPlan;
using exc::ApproachProblem;
using exc::kApproachSamples;
using exc::Vec3;

constexpr double kPeriod = 0.001;  // s, the controller's 1 kHz loop
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

// The machine's joint range less the margin, from the model's stroke limits.
Vec3 margin() { return Vec3::Constant(params().limits.joint_margin); }
Vec3 lower() { return exc::ExcavatorModel(params()).joint_lower_limits() + margin(); }
Vec3 upper() { return exc::ExcavatorModel(params()).joint_upper_limits() - margin(); }
Vec3 mid() { return 0.5 * (lower() + upper()); }
// A pose a share f_i of the way from the lower end of each joint's range to its upper end.
Vec3 pose(double f0, double f1, double f2) {
  const Vec3 lo = lower(), hi = upper();
  return lo + Vec3(f0, f1, f2).cwiseProduct(hi - lo);
}

// The real limits with a tip box no pose of the arm leaves: for the checks of speed and range alone.
exc::LimitParams open_box() {
  exc::LimitParams lim = params().limits;
  lim.tip_box_x = {-100.0, 100.0};
  lim.tip_box_y = {-100.0, 100.0};
  return lim;
}

// The quintic time law h(s) = 10 s^3 - 15 s^4 + 6 s^5, written here again.
double quintic(double s) { return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); }
Vec3 on_path(const Vec3& a, const Vec3& b, std::size_t k) {
  return a + quintic(static_cast<double>(k) / static_cast<double>(kApproachSamples)) * (b - a);
}

// The peak |dq_i/dt| of the plan's reference, by central differences on a 0.1 ms grid.
Vec3 peak_speed(const ApproachPlan& plan, double t_start) {
  constexpr double dt = 1e-4;
  Vec3 peak = Vec3::Zero();
  for (double t = t_start - 0.01; t <= t_start + plan.move_time + 0.01; t += dt) {
    const Vec3 v = (plan.reference.at(t + dt).q - plan.reference.at(t - dt).q) / (2.0 * dt);
    peak = peak.cwiseMax(v.cwiseAbs());
  }
  return peak;
}

TEST(ApproachMove, PeakJointSpeedIsTheSpeedFractionOfTheLimitOnTheLimitingJoint) {
  const exc::ExcavatorModel model(params());
  const exc::LimitParams lim = open_box();
  struct Move {
    Vec3 from, to;
  };
  // Each joint across its whole range with the others still, then all three at once.
  const Move moves[] = {{pose(0.02, 0.5, 0.5), pose(0.98, 0.5, 0.5)},
                        {pose(0.5, 0.02, 0.5), pose(0.5, 0.98, 0.5)},
                        {pose(0.5, 0.5, 0.98), pose(0.5, 0.5, 0.02)},
                        {pose(0.1, 0.9, 0.2), pose(0.8, 0.15, 0.9)}};
  for (const Move& m : moves) {
    const double t_start = 3.0;
    const ApproachPlan plan = exc::plan_approach(model, lim, m.from, m.to, t_start, kPeriod);
    ASSERT_TRUE(plan.ok());
    EXPECT_GT(plan.move_time, exc::kApproachMinTime + 0.5) << "a long move: its speed sets its time";
    const Vec3 peak = peak_speed(plan, t_start);
    double highest_share = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const double allowed = exc::kApproachSpeedFraction * lim.joint_speed_limit[i];
      EXPECT_LE(peak[static_cast<int>(i)], allowed * (1.0 + 1e-12)) << "joint " << i;
      highest_share = std::fmax(highest_share, peak[static_cast<int>(i)] / allowed);
    }
    EXPECT_GE(highest_share, 0.99) << "the limiting joint reaches its share, but for the rounding to periods";
  }
}

TEST(ApproachMove, MoveTimeIsAWholeNumberOfPeriodsAndAtLeastTheMinimum) {
  const exc::ExcavatorModel model(params());
  const Vec3 a = pose(0.3, 0.7, 0.4);
  for (const double period : {0.001, 0.0025, 0.003, 0.01, 0.07}) {
    for (const Vec3& b : {a, Vec3(a + Vec3(1e-4, 0, 0)), pose(0.35, 0.6, 0.5), pose(0.9, 0.1, 0.9)}) {
      const ApproachPlan plan = exc::plan_approach(model, open_box(), a, b, 0.0, period);
      ASSERT_TRUE(plan.ok());
      const double n = plan.move_time / period;
      EXPECT_NEAR(n, std::round(n), 1e-9) << "period " << period;
      EXPECT_GE(plan.move_time, exc::kApproachMinTime);
    }
  }
  // A move of nothing (or nearly nothing) takes the minimum time: on the 1 ms loop exactly, on a
  // 3 ms one the first whole number of periods past it.
  for (const Vec3& b : {a, Vec3(a + Vec3(1e-4, -1e-4, 1e-4))}) {
    EXPECT_EQ(exc::plan_approach(model, open_box(), a, b, 0.0, kPeriod).move_time, exc::kApproachMinTime);
    EXPECT_NEAR(exc::plan_approach(model, open_box(), a, b, 0.0, 0.003).move_time, 167 * 0.003, 1e-12);
  }
}

TEST(ApproachMove, TheReferenceStartsAtTheMachineAndEndsAtTheContourStartAtRest) {
  const exc::ExcavatorModel model(params());
  const Vec3 from = pose(0.2, 0.8, 0.3), to = pose(0.7, 0.3, 0.6);
  const double t_start = 12.345;
  const ApproachPlan plan = exc::plan_approach(model, open_box(), from, to, t_start, kPeriod);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan.sample, kApproachSamples) << "every sample checked";
  const double t_end = t_start + plan.move_time;
  EXPECT_EQ(plan.reference.at(t_start).q, from);
  EXPECT_EQ(plan.reference.at(t_start).qd, Vec3::Zero());
  EXPECT_LT((plan.reference.at(t_end).q - to).norm(), 1e-12);
  EXPECT_EQ(plan.reference.at(t_end).qd, Vec3::Zero());
  // At rest by finite differences too: a quintic's speed a step from its end is O(step^2).
  constexpr double dt = 1e-4;
  EXPECT_LT((plan.reference.at(t_start + dt).q - plan.reference.at(t_start).q).norm() / dt, 1e-5);
  EXPECT_LT((plan.reference.at(t_end).q - plan.reference.at(t_end - dt).q).norm() / dt, 1e-5);
  // It holds the ends outside the move.
  EXPECT_EQ(plan.reference.at(t_start - 1.0).q, from);
  EXPECT_LT((plan.reference.at(t_end + 1.0).q - to).norm(), 1e-12);
}

TEST(ApproachMove, AContourStartFromRestOnTheRealMachinePasses) {
  const exc::ExcavatorModel model(params());
  const auto to = model.inverse_kinematics(Vec3(2.35, -0.30, -100.0 * kRadPerDeg));  // the trench pass's first point
  ASSERT_TRUE(to.has_value());
  const ApproachPlan plan = exc::plan_approach(model, params().limits, mid(), *to, 0.0, kPeriod);
  EXPECT_TRUE(plan.ok()) << "problem " << static_cast<int>(plan.problem) << " at sample " << plan.sample;
}

// Boom down, the arm swung from folded to stretched: both ends are inside the machine's tip box,
// the straight joint-space path between them takes the tip below its lower end.
TEST(ApproachMove, ABoomDownArmSwingThatDipsBelowTheTipBoxIsRefusedWhereItLeaves) {
  const exc::ExcavatorModel model(params());
  const exc::LimitParams& lim = params().limits;
  const Vec3 folded = pose(0.06, 0.07, 0.94), stretched = pose(0.06, 0.72, 0.94);
  for (const auto& [a, b] : {std::pair{folded, stretched}, std::pair{stretched, folded}}) {
    ASSERT_TRUE(exc::tip_inside_box(model.forward_kinematics(a), lim));
    ASSERT_TRUE(exc::tip_inside_box(model.forward_kinematics(b), lim));
    std::size_t k = 0;
    for (; k <= kApproachSamples; ++k) {
      const double y = model.forward_kinematics(on_path(a, b, k)).y();
      ASSERT_GT(std::abs(y - lim.tip_box_y[0]), 1e-9) << "sample " << k << " too near the box to tell";
      if (y < lim.tip_box_y[0]) break;
    }
    ASSERT_LT(k, kApproachSamples) << "the path must dip below the box";
    const ApproachPlan plan = exc::plan_approach(model, lim, a, b, 0.0, kPeriod);
    EXPECT_EQ(plan.problem, ApproachProblem::kOutsideTipBox);
    EXPECT_EQ(plan.sample, k);
  }
}

TEST(ApproachMove, TheTipBoxIncludesItsBounds) {
  const exc::ExcavatorModel model(params());
  const Vec3 q = pose(0.4, 0.5, 0.6);
  const Vec3 tip = model.forward_kinematics(q);
  exc::LimitParams lim = params().limits;
  lim.tip_box_y[0] = tip.y();
  lim.tip_box_x[1] = tip.x();
  EXPECT_TRUE(exc::plan_approach(model, lim, q, q, 0.0, kPeriod).ok());
  lim.tip_box_y[0] = std::nextafter(tip.y(), 10.0);
  const ApproachPlan plan = exc::plan_approach(model, lim, q, q, 0.0, kPeriod);
  EXPECT_EQ(plan.problem, ApproachProblem::kOutsideTipBox);
  EXPECT_EQ(plan.sample, 0u);
}

TEST(ApproachMove, AJointOutsideItsRangeIsRefusedWithTheJointWhereItLeaves) {
  const exc::ExcavatorModel model(params());
  const Vec3 lo = lower(), hi = upper();
  for (int j = 0; j < 3; ++j) {
    // q_to past the upper end: the first sample at or past it.
    Vec3 to = mid();
    to[j] = hi[j] + 0.05;
    std::size_t k = 0;
    for (; k <= kApproachSamples; ++k) {
      const double qj = on_path(mid(), to, k)[j];
      ASSERT_GT(std::abs(qj - hi[j]), 1e-9) << "sample " << k << " too near the end to tell";
      if (qj > hi[j]) break;
    }
    ASSERT_LE(k, kApproachSamples);
    ApproachPlan plan = exc::plan_approach(model, open_box(), mid(), to, 0.0, kPeriod);
    EXPECT_EQ(plan.problem, ApproachProblem::kJointRange);
    EXPECT_EQ(plan.joint, j);
    EXPECT_EQ(plan.sample, k);
    // q_to on the end itself: the range is strict, so the last sample is refused. From within a
    // factor 1.25 of the end, so that to - from is exact and the reference's end from + (to - from)
    // is the end to the bit (from further away it may be an ulp inside, and pass).
    Vec3 near_end = mid();
    near_end[j] = hi[j] - 0.25 * std::abs(hi[j]);
    ASSERT_GT(near_end[j], lo[j]);
    to[j] = hi[j];
    plan = exc::plan_approach(model, open_box(), near_end, to, 0.0, kPeriod);
    EXPECT_EQ(plan.problem, ApproachProblem::kJointRange);
    EXPECT_EQ(plan.joint, j);
    EXPECT_EQ(plan.sample, kApproachSamples);
    // q_from below the lower end: the first sample.
    Vec3 from = mid();
    from[j] = lo[j] - 1e-6;
    plan = exc::plan_approach(model, open_box(), from, mid(), 0.0, kPeriod);
    EXPECT_EQ(plan.problem, ApproachProblem::kJointRange);
    EXPECT_EQ(plan.joint, j);
    EXPECT_EQ(plan.sample, 0u);
  }
}

TEST(ApproachMove, NonFiniteInputIsRefused) {
  const exc::ExcavatorModel model(params());
  const exc::LimitParams& lim = params().limits;
  const Vec3 a = pose(0.3, 0.6, 0.5), b = pose(0.5, 0.4, 0.6);
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    for (const double bad : {kNaN, inf, -inf}) {
      Vec3 q = a;
      q[i] = bad;
      EXPECT_EQ(exc::plan_approach(model, lim, q, b, 0.0, kPeriod).problem, ApproachProblem::kNonFinite);
      EXPECT_EQ(exc::plan_approach(model, lim, a, q, 0.0, kPeriod).problem, ApproachProblem::kNonFinite);
    }
  }
  for (const double bad : {kNaN, inf}) {
    EXPECT_EQ(exc::plan_approach(model, lim, a, b, bad, kPeriod).problem, ApproachProblem::kNonFinite);
    EXPECT_EQ(exc::plan_approach(model, lim, a, b, 0.0, bad).problem, ApproachProblem::kNonFinite);
  }
  // No whole number of a period that is not above zero.
  EXPECT_EQ(exc::plan_approach(model, lim, a, b, 0.0, 0.0).problem, ApproachProblem::kNonFinite);
  EXPECT_EQ(exc::plan_approach(model, lim, a, b, 0.0, -kPeriod).problem, ApproachProblem::kNonFinite);
  // A joint with no speed cannot move (no finite duration); one that does not move needs none.
  exc::LimitParams still = lim;
  still.joint_speed_limit[1] = 0.0;
  const ApproachPlan refused = exc::plan_approach(model, still, a, b, 0.0, kPeriod);
  EXPECT_EQ(refused.problem, ApproachProblem::kNonFinite);
  EXPECT_EQ(refused.move_time, 0.0);
  Vec3 b_arm_still = b;
  b_arm_still[1] = a[1];
  EXPECT_TRUE(exc::plan_approach(model, still, a, b_arm_still, 0.0, kPeriod).ok());
}

TEST(ApproachMove, PlanningAllocatesNothing) {
  const exc::ExcavatorModel model(params());
  const Vec3 a = pose(0.3, 0.6, 0.5), b = pose(0.5, 0.4, 0.6);
  Vec3 outside = b;
  outside[0] = upper()[0] + 0.1;
  ApproachPlan ok, refused;
  const long n = exc::test::allocations_in([&] {
    ok = exc::plan_approach(model, params().limits, a, b, 0.0, kPeriod);
    refused = exc::plan_approach(model, params().limits, a, outside, 0.0, kPeriod);
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(refused.problem, ApproachProblem::kJointRange);
  EXPECT_TRUE(exc::test::counter_sees_an_allocation());
}

}  // namespace
