// The contour check (firmware/contouring/contour_check.hpp) against independent expectations:
// the reach from the link lengths and the arm's range from the forward kinematics of its limit,
// the tip box from the line's own time law, joint speeds from finite differences of the inverse
// kinematics; the scenario files' contours pass; stepped in any budget it gives the all-at-once
// result bit for bit, and a step allocates nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>

#include "firmware/contouring/contour_check.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"
#include "tests/support/allocation_counter.hpp"

namespace {

using exc::kRadPerDeg;

using exc::ContourChecker;
using exc::ContourProblem;
using exc::Vec2;
using exc::Vec3;

constexpr double kPhi = -100.0 * kRadPerDeg;

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

// The line's quintic time law h(s) = 10 s^3 - 15 s^4 + 6 s^5, written here again.
double quintic(double s) { return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s); }

// A line along which the wrist (the bucket pivot) moves radially from the boom pivot, at angle
// alpha, from distance rho_a to rho_b in 1 s: the arm angle depends on that distance alone.
exc::LineContour radial_line(double rho_a, double rho_b, double alpha = 5.0 * kRadPerDeg) {
  const double l3 = params().links[2].length;
  exc::LineContour c;
  c.start = rho_a * Vec2(std::cos(alpha), std::sin(alpha)) + l3 * Vec2(std::cos(kPhi), std::sin(kPhi));
  c.theta = alpha;
  c.travel = rho_b - rho_a;
  c.duration = 1.0;
  c.phi = kPhi;
  return c;
}

// The radial line from rho_a to rho_b checked: refused with `problem` at the first k of its grid
// whose wrist distance reaches rho_limit (the grid must keep clear of it to tell).
exc::ContourCheckResult expect_refused_where_it_reaches(const exc::LimitParams& lim, double rho_a, double rho_b,
                                                        double rho_limit, ContourProblem problem) {
  const std::size_t n = ContourChecker::kLineSamples;
  std::size_t k = 0;
  for (; k <= n; ++k) {
    const double rho = rho_a + quintic(static_cast<double>(k) / static_cast<double>(n)) * (rho_b - rho_a);
    EXPECT_GT(std::abs(rho - rho_limit), 1e-9) << "sample " << k << " too near the limit to tell";
    if (rho >= rho_limit) break;
  }
  EXPECT_GT(k, 0u);
  EXPECT_LE(k, n);
  const exc::ExcavatorModel model(params());
  const auto res = exc::check_contour(model, lim, radial_line(rho_a, rho_b));
  EXPECT_EQ(res.problem, problem);
  EXPECT_EQ(res.sample, k);
  EXPECT_DOUBLE_EQ(res.t, static_cast<double>(k) / static_cast<double>(n));
  EXPECT_EQ(res.r.z(), kPhi);
  return res;
}

exc::PathContour trench(double speed = 0.12, double ramp = 1.0) {
  const Vec2 w[] = {Vec2(2.35, -0.30), Vec2(2.00, -0.65), Vec2(1.70, -0.65), Vec2(1.40, -0.35)};
  exc::PathContour c;
  EXPECT_TRUE(c.geometry.build(w, 4, 0.15, 0.06).ok());
  c.profile = exc::SpeedProfile{0.5, c.geometry.length(), speed, ramp};
  c.phi = kPhi;
  return c;
}

// Joint speeds by central differences of the inverse kinematics along the contour.
Vec3 joint_speed_fd(const exc::ExcavatorModel& model, const exc::Contour& c, double t) {
  const double h = 1e-5;
  const auto a = model.inverse_kinematics(c.at(t - h).r), b = model.inverse_kinematics(c.at(t + h).r);
  EXPECT_TRUE(a && b);
  return a && b ? Vec3((*b - *a) / (2.0 * h)) : Vec3(Vec3::Constant(std::nan("")));
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0; }
bool same_result(const exc::ContourCheckResult& a, const exc::ContourCheckResult& b) {
  return a.problem == b.problem && a.sample == b.sample && same_bits(a.t, b.t) && same_bits(a.r, b.r) &&
         a.joint == b.joint && same_bits(a.value, b.value) && same_bits(a.limit, b.limit) && same_bits(a.start_q, b.start_q);
}

TEST(ContourCheck, ALineOutwardStopsAtTheArmsLimitFromTheForwardKinematics) {
  const exc::ExcavatorModel model(params());
  const exc::LimitParams& lim = params().limits;
  // The arm at its upper end less the margin: the wrist distance there, from r(q) (any boom angle).
  const double arm_max = model.joint_upper_limits()[1] - lim.joint_margin;
  const Vec3 tip = model.forward_kinematics(Vec3(0.3, arm_max, -1.5));
  const double l3 = params().links[2].length;
  const double rho_limit = (tip.head<2>() - l3 * Vec2(std::cos(tip.z()), std::sin(tip.z()))).norm();
  const auto res = expect_refused_where_it_reaches(lim, 2.2, rho_limit + 0.02, rho_limit, ContourProblem::kJointRange);
  EXPECT_EQ(res.joint, 1);
  EXPECT_EQ(res.limit, arm_max);
  EXPECT_GE(res.value, arm_max);
  EXPECT_LT(res.value, arm_max + 0.01);  // one grid step past it at most
  std::printf("arm limit %.4f deg at wrist distance %.5f m: refused at sample %zu of %zu, arm %.4f deg\n",
              arm_max / kRadPerDeg, rho_limit, res.sample, ContourChecker::kLineSamples, res.value / kRadPerDeg);
}

TEST(ContourCheck, ALinePastTheLinkLengthsIsOutOfReachAtTheExpectedSample) {
  const exc::ExcavatorModel model(params());
  exc::LimitParams lim = params().limits;
  lim.joint_margin = -0.5;  // rad: the ranges widened (the arm straight is inside) so that only the reach refuses
  const double reach = params().links[0].length + params().links[1].length;  // the wrist's, arm straight
  const auto res = expect_refused_where_it_reaches(lim, 2.3, reach + 0.01, reach, ContourProblem::kOutOfReach);
  EXPECT_EQ(res.joint, -1);
  std::printf("reach l1 + l2 = %.5f m: out of reach at sample %zu (the line ends 0.01 m beyond)\n", reach, res.sample);
  // The same line within the reach passes.
  EXPECT_TRUE(exc::check_contour(model, lim, radial_line(2.3, reach - 0.01)).ok());
}

TEST(ContourCheck, APointOutsideTheTipBoxIsRefusedThere) {
  const exc::ExcavatorModel model(params());
  exc::LimitParams lim = params().limits;
  lim.tip_box_x[0] = 1.8;  // m: Case 1's line runs from x = 2.3 to 1.5
  exc::LineContour c;
  c.start = Vec2(2.3, -0.4);
  c.travel = -0.8;
  c.duration = 8.0;
  c.phi = kPhi;
  std::size_t k = 0;
  const std::size_t n = ContourChecker::kLineSamples;
  while (k <= n && !(2.3 - 0.8 * quintic(static_cast<double>(k) / static_cast<double>(n)) < 1.8)) ++k;
  const auto res = exc::check_contour(model, lim, c);
  EXPECT_EQ(res.problem, ContourProblem::kOutsideTipBox);
  EXPECT_EQ(res.sample, k);
  EXPECT_LT(res.r.x(), 1.8);
  EXPECT_NEAR(res.r.x(), 2.3 - 0.8 * quintic(static_cast<double>(k) / static_cast<double>(n)), 1e-12);
  EXPECT_EQ(res.r.y(), -0.4);

  // A path: the trench (down to y = -0.65) below a box ending at y = -0.55, first met on the first
  // leg's straight part (its corner begins about 0.09 m before waypoint 1, at y = -0.585).
  lim = params().limits;
  lim.tip_box_y[0] = -0.55;
  const auto p = exc::check_contour(model, lim, trench());
  EXPECT_EQ(p.problem, ContourProblem::kOutsideTipBox);
  EXPECT_LT(p.r.y(), -0.55);
  EXPECT_GT(p.r.y(), -0.55 - 1e-3);  // the first sample past the edge (samples about 0.5 mm apart)
  // On the line from waypoint 0 (2.35, -0.30) to 1 (2.00, -0.65): x - y = 2.65.
  EXPECT_NEAR(p.r.x() - p.r.y(), 2.65, 1e-9);
}

TEST(ContourCheck, AFasterPathIsRefusedForJointSpeedAsFiniteDifferencesSay) {
  const exc::ExcavatorModel model(params());
  const exc::LimitParams& lim = params().limits;
  double passed = 0.0;
  for (double speed = 0.2; speed <= 2.0; speed += 0.1) {
    const exc::Contour c(trench(speed, 0.5));
    const auto res = exc::check_contour(model, lim, c);
    if (res.ok()) {
      passed = speed;
      continue;
    }
    ASSERT_EQ(res.problem, ContourProblem::kJointSpeed) << speed;
    ASSERT_GT(passed, 0.0) << "the slowest path tried was refused";
    const Vec3 fd = joint_speed_fd(model, c, res.t);
    const auto j = static_cast<std::size_t>(res.joint);
    EXPECT_EQ(res.limit, lim.joint_speed_limit[j]);
    EXPECT_GT(std::abs(res.value), res.limit);
    EXPECT_NEAR(res.value, fd[res.joint], 1e-6 * std::abs(fd[res.joint]));
    EXPECT_GT(std::abs(fd[res.joint]), lim.joint_speed_limit[j]);
    for (int i = res.joint + 1; i < 3; ++i) EXPECT_LE(std::abs(fd[i]), lim.joint_speed_limit[static_cast<std::size_t>(i)]);
    std::printf("%.1f m/s refused at t = %.4f s: %s %.3f deg/s (finite differences %.3f) over %.0f; %.1f m/s passed\n",
                speed, res.t, exc::kJointNames[j], res.value / kRadPerDeg, fd[res.joint] / kRadPerDeg,
                lim.joint_speed_limit[j] / kRadPerDeg, passed);

    // The speed that passed is within the limits at every sample by finite differences too.
    const exc::Contour ok(trench(passed, 0.5));
    double worst = 0.0;
    for (std::size_t k = 0; k <= ContourChecker::kPathSamples; ++k) {
      const double t = ok.motion_start() + (ok.motion_end() - ok.motion_start()) * static_cast<double>(k) /
                                               static_cast<double>(ContourChecker::kPathSamples);
      const Vec3 q = joint_speed_fd(model, ok, t);
      for (std::size_t i = 0; i < 3; ++i)
        worst = std::max(worst, std::abs(q[static_cast<Eigen::Index>(i)]) / lim.joint_speed_limit[i]);
    }
    EXPECT_LT(worst, 1.0);
    std::printf("at %.1f m/s the highest joint speed is %.3f of its limit\n", passed, worst);
    return;
  }
  FAIL() << "no speed up to 2 m/s exceeded a joint speed limit";
}

TEST(ContourCheck, TheScenarioFilesContoursPassAndStartWhereTheLoaderStarts) {
  const exc::ExcavatorModel model(params());
  for (const char* file : {"case1_horizontal.toml", "case2_slope45.toml", "trench_pass.toml"}) {
    const exc::Scenario sc = exc::load_scenario(std::string(EXC_SOURCE_DIR "/scenarios/") + file, params());
    const exc::Contour& c = sc.controller.contour;
    const auto res = exc::check_contour(model, params().limits, c);
    EXPECT_TRUE(res.ok()) << file << ": problem " << static_cast<int>(res.problem) << " at sample " << res.sample;
    const std::size_t n = c.kind == exc::ContourKind::kPath ? ContourChecker::kPathSamples : ContourChecker::kLineSamples;
    EXPECT_EQ(res.sample, n) << file;  // the last sample checked
    const auto q0 = model.inverse_kinematics(c.at(c.motion_start()).r);
    ASSERT_TRUE(q0) << file;
    EXPECT_TRUE(same_bits(res.start_q, *q0)) << file;
    EXPECT_TRUE(same_bits(res.start_q, sc.controller.q_initial)) << file << ": the files have no [initial]";
  }
}

TEST(ContourCheck, SteppedInAnyBudgetItGivesTheAllAtOnceResultBitForBit) {
  const exc::ExcavatorModel model(params());
  exc::LimitParams box = params().limits;
  box.tip_box_y[0] = -0.55;
  struct Case {
    const char* name;
    exc::Contour contour;
    exc::LimitParams limits;
  };
  exc::LineContour line;
  line.start = Vec2(2.3, -0.4);
  line.travel = -0.8;
  line.duration = 8.0;
  line.phi = kPhi;
  const Case cases[] = {{"line", line, params().limits},
                        {"trench", trench(), params().limits},
                        {"trench outside the box", trench(), box},
                        {"fast trench", trench(2.0, 0.5), params().limits}};
  for (const auto& c : cases) {
    const auto whole = exc::check_contour(model, c.limits, c.contour);
    ContourChecker checker(model, c.limits);
    for (std::size_t budget : {1u, 7u, 50u}) {
      checker.start(c.contour);  // the same checker again: start() forgets the last check
      EXPECT_FALSE(checker.done());
      EXPECT_FALSE(checker.step(0)) << "no budget, no progress";
      std::size_t steps = 0;
      while (!checker.step(budget)) ++steps;
      ++steps;
      EXPECT_TRUE(checker.done());
      EXPECT_TRUE(same_result(checker.result(), whole)) << c.name << ", budget " << budget;
      EXPECT_EQ(checker.samples_checked(), whole.sample + 1) << c.name;
      EXPECT_EQ(steps, (whole.sample + budget) / budget) << c.name << ", budget " << budget;
      EXPECT_TRUE(checker.step(budget)) << "done stays done";
      EXPECT_TRUE(same_result(checker.result(), whole)) << c.name;
    }
    std::printf("%s: %s after %zu samples\n", c.name, whole.ok() ? "passes" : "refused", whole.sample + 1);
  }
}

TEST(ContourCheck, NotStartedThereIsNothingToCheck) {
  const exc::ExcavatorModel model(params());
  ContourChecker checker(model, params().limits);
  EXPECT_FALSE(checker.step(1000));
  EXPECT_FALSE(checker.done());
  EXPECT_EQ(checker.samples_checked(), 0u);
}

TEST(ContourCheck, StartAndStepAllocateNothing) {
  const exc::ExcavatorModel model(params());
  ContourChecker checker(model, params().limits);
  const exc::Contour ok(trench()), fast(trench(2.0, 0.5));
  bool finished = true;
  exc::ContourCheckResult whole;
  const long n = exc::test::allocations_in([&] {
    for (const exc::Contour* c : {&ok, &fast}) {
      checker.start(*c);
      while (!checker.step(50)) {
      }
      finished = finished && checker.done();
    }
    whole = exc::check_contour(model, params().limits, ok);
  });
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(finished);
  EXPECT_TRUE(whole.ok());
  EXPECT_TRUE(exc::test::counter_sees_an_allocation());
}

TEST(ContourCheck, JointRangeIsStrictAndRefusesNaNAndCornersMeetTheCurvatureLimit) {
  const exc::ExcavatorModel model(params());
  const exc::JointRange r = exc::allowed_joint_range(model, params().limits);
  const Vec3 mid = 0.5 * (r.lower + r.upper);
  EXPECT_EQ(exc::joint_outside_range(mid, r), -1);
  for (int i = 0; i < 3; ++i) {
    Vec3 q = mid;
    q[i] = r.lower[i];
    EXPECT_EQ(exc::joint_outside_range(q, r), i) << "the end itself is outside";
    q[i] = r.upper[i];
    EXPECT_EQ(exc::joint_outside_range(q, r), i);
    q[i] = std::nan("");
    EXPECT_EQ(exc::joint_outside_range(q, r), i);
  }
  EXPECT_EQ(r.upper[1], model.joint_upper_limits()[1] - params().limits.joint_margin);
  exc::LimitParams lim = params().limits;
  lim.max_path_curvature = 10.0;  // 1/m: corners of 0.1 m or more
  EXPECT_TRUE(exc::path_corner_within_limit(0.1, lim));
  EXPECT_TRUE(exc::path_corner_within_limit(0.15, lim));
  EXPECT_FALSE(exc::path_corner_within_limit(0.09, lim));
}

}  // namespace
