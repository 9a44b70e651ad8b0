// The approach move through the MuJoCo + hydraulics plant: a machine that stands away from the
// contour's start is armed, goes there by the joint-space move (within the speed share it was
// planned with, the tip inside the box), and the contouring law takes over from the first period
// the tip holds the start within its bounds, with contour time 0 there; then it keeps the bounds.
// A move that would leave the tip box is refused at the arm. Numbers print.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "firmware/control/approach_move.hpp"
#include "firmware/control/period_flags.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "tests/support/node_harness.hpp"

namespace {

using exc::kRadPerDeg;


const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

struct ApproachRun {
  std::vector<exc::Sample> samples;
  exc::NodeCounters counters;
  exc::RunSummary summary;
  exc::Vec3 start_q;  // the contour's start pose (inverse kinematics)
  double planned_s = 0;
};

// Case 1 (proposed), the plant starting at the contour's start pose plus `offset` (rad).
ApproachRun run_from(const exc::Vec3& offset, double duration) {
  exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", params());
  sc.duration = duration;
  sc.settle_window = 1.0;
  ApproachRun r;
  r.start_q = sc.controller.q_initial;
  sc.controller.q_initial += offset;
  const exc::ExcavatorModel model(params());
  r.planned_s = exc::plan_approach(model, params().limits, sc.controller.q_initial, r.start_q, 0.0, 1e-3).move_time;
  exc::RunOptions opt;
  opt.on_sample = [&](const exc::Sample& s) { r.samples.push_back(s); };
  opt.on_finish = [&](const exc::NodeCounters& c, const exc::faults::FaultInjector*) { r.counters = c; };
  r.summary = exc::run_lockstep(params(), sc, opt);
  return r;
}

TEST(Approach, AMachineAwayFromTheStartIsBroughtThereAndTheContourStartsFromIt) {
  const exc::Vec3 offset(10.0 * kRadPerDeg, -25.0 * kRadPerDeg, 30.0 * kRadPerDeg);
  const ApproachRun r = run_from(offset, 6.0);
  ASSERT_GT(r.planned_s, 0.5);
  EXPECT_EQ(r.counters.approaches, 1u);
  EXPECT_EQ(r.counters.approach_failures, 0u);
  EXPECT_EQ(r.counters.arms, 1u);
  // The approach: from the first period, for at least the planned time and at most 1 s more.
  std::size_t n = 0;
  while (n < r.samples.size() && (r.samples[n].out.flags & exc::kFlagApproach)) ++n;
  ASSERT_GT(n, 0u);
  const double approach_s = static_cast<double>(n) * 1e-3;
  EXPECT_GE(approach_s + 1e-9, r.planned_s);
  EXPECT_LE(approach_s, r.planned_s + exc::ControllerNode::kApproachSettleTime);
  for (std::size_t k = n; k < r.samples.size(); ++k)
    ASSERT_FALSE(r.samples[k].out.flags & exc::kFlagApproach) << "period " << k << ": an approach after the contour began";
  // Along the move: every joint below its speed limit, the tip inside the box, always armed.
  const exc::LimitParams& lim = params().limits;
  const exc::ExcavatorModel model(params());
  exc::Vec3 peak = exc::Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const exc::Sample& s = r.samples[k];
    EXPECT_EQ(s.mode, 2) << "period " << k;
    peak = peak.cwiseMax(s.qd_true.cwiseAbs());
    EXPECT_TRUE(exc::tip_inside_box(model.forward_kinematics(s.m.q), lim)) << "period " << k;
  }
  std::printf("approach: planned %.3f s, ran %.3f s; peak joint speeds %.1f %.1f %.1f deg/s (limits %.0f %.0f %.0f)\n",
              r.planned_s, approach_s, peak[0] / kRadPerDeg, peak[1] / kRadPerDeg, peak[2] / kRadPerDeg, lim.joint_speed_limit[0] / kRadPerDeg,
              lim.joint_speed_limit[1] / kRadPerDeg, lim.joint_speed_limit[2] / kRadPerDeg);
  // Planned at kApproachSpeedFraction (0.5) of each limit; the joint PD's overshoot on it stays
  // within a fifth of that share.
  for (int i = 0; i < 3; ++i)
    EXPECT_LT(peak[i], 1.2 * exc::kApproachSpeedFraction * lim.joint_speed_limit[static_cast<std::size_t>(i)]) << "joint " << i;
  // The contour from there: its reference at contour time 0 in the first period, every error
  // inside its bound to the end, no fault.
  ASSERT_LT(n + 100, r.samples.size());
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", params());
  EXPECT_EQ(r.samples[n].out.control.r_ref, sc.controller.contour.at(0.0).r);
  std::array<double, 3> worst{};
  for (std::size_t k = n; k < r.samples.size(); ++k) {
    const exc::Sample& s = r.samples[k];
    EXPECT_EQ(s.mode, 2) << "period " << k;
    for (int i = 0; i < 3; ++i) {
      worst[static_cast<std::size_t>(i)] = std::max(worst[static_cast<std::size_t>(i)], std::abs(s.out.control.eps[i]) / s.out.control.bound[i]);
      EXPECT_LT(std::abs(s.out.control.eps[i]), s.out.control.bound[i]) << "period " << k << " channel " << i;
    }
  }
  std::printf("contour after the approach: max |eps|/b %.2f %.2f %.2f\n", worst[0], worst[1], worst[2]);
}

// On the start already (Case 1 as the file has it): no approach, the contour from the first period.
TEST(Approach, AMachineOnTheStartNeedsNone) {
  const ApproachRun r = run_from(exc::Vec3::Zero(), 0.5);
  EXPECT_EQ(r.counters.approaches, 0u);
  for (const exc::Sample& s : r.samples) ASSERT_FALSE(s.out.flags & exc::kFlagApproach);
}

// A move whose tip would dip below the tip box on its way is refused at the arm (kBadStart),
// and nothing moves. The box's lower end is raised (a machine file's edit) between the lowest
// point of the straight joint path from a pose away from the start and the lower of its ends.
TEST(Approach, AMoveThatWouldLeaveTheTipBoxIsRefusedAtTheArm) {
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", params());
  const exc::ExcavatorModel model(params());
  const exc::Vec3 start = sc.controller.q_initial;
  // Arm far in (a search over poses around the start found the deepest dip here): the tip's
  // path in joint space swings below both of its ends.
  const exc::Vec3 away = start + exc::Vec3(-4.0 * kRadPerDeg, -60.0 * kRadPerDeg, -20.0 * kRadPerDeg);
  double path_low = 1e9;
  for (int k = 0; k <= 100; ++k) path_low = std::min(path_low, model.forward_kinematics(start + (away - start) * (k / 100.0)).y());
  const double ends_low = std::min(model.forward_kinematics(start).y(), model.forward_kinematics(away).y());
  std::printf("tip y: path lowest %.4f m, ends lowest %.4f m\n", path_low, ends_low);
  ASSERT_LT(path_low, ends_low - 0.005) << "the path must dip below its ends (choose another pose)";
  const double box_low = 0.5 * (path_low + ends_low);
  exc::test::NodeHarness h("case1_horizontal", false, false, [&](exc::MachineParams& m) { m.limits.tip_box_y[0] = box_low; });
  const auto period_at = [&](const exc::Vec3& q) {
    h.node.begin_cycle();
    for (int j = 0; j < 3; ++j) h.node.on_frame(h.encoder(j, q[j]));
    h.node.on_frame(h.valve_status_at_rest(q));
    return h.node.end_cycle();
  };
  for (int k = 0; k < 5; ++k) period_at(away);
  ASSERT_EQ(h.node.mode(), exc::NodeMode::kReady);
  h.node.on_frame(h.request(static_cast<std::uint8_t>(exc::protocol::OperatorRequest::kArm)));
  period_at(away);
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kReady);
  EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kBadStart);
  EXPECT_EQ(h.node.counters().approaches, 0u);
  EXPECT_FALSE(h.node.last_period().controlled);
  // The same pose with the machine file's box: the move is inside it, the arm begins it.
  exc::test::NodeHarness ok("case1_horizontal");
  for (int k = 0; k < 5; ++k) {
    ok.node.begin_cycle();
    for (int j = 0; j < 3; ++j) ok.node.on_frame(ok.encoder(j, away[j]));
    ok.node.on_frame(ok.valve_status_at_rest(away));
    ok.node.end_cycle();
  }
  ok.node.on_frame(ok.request(static_cast<std::uint8_t>(exc::protocol::OperatorRequest::kArm)));
  ok.node.begin_cycle();
  for (int j = 0; j < 3; ++j) ok.node.on_frame(ok.encoder(j, away[j]));
  ok.node.on_frame(ok.valve_status_at_rest(away));
  ok.node.end_cycle();
  EXPECT_EQ(ok.node.mode(), exc::NodeMode::kArmed);
  EXPECT_TRUE(ok.node.approaching());
  EXPECT_EQ(ok.node.counters().approaches, 1u);
}

}  // namespace
