// A digging sequence through the MuJoCo + hydraulics plant with soil: the trench pass three times,
// 0.1 m deeper each time (sim/scenario/digging.hpp), sent as three jobs to a controller started
// with the tuning only; the operator arms the first and confirms each next one when the
// controller reports the pass ended (an arm per pass). Each pass after the first begins with the
// approach move from the trench's far end back to its entry; each keeps every bound of the
// proposed law, and its reference and the true tip reach that pass's depth. Numbers print.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "firmware/control/period_flags.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "sim/scenario/digging.hpp"

namespace {

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

TEST(Digging, ThreePassesAtGrowingDepthAnArmEachEveryBoundKept) {
  const std::string file = EXC_SOURCE_DIR "/scenarios/trench_pass.toml";
  exc::Scenario sc = exc::load_scenario(file, params());
  ASSERT_TRUE(sc.job.has_value());
  const std::vector<exc::JobDefinition> passes = exc::digging_passes(*sc.job, 3, 0.1);
  ASSERT_EQ(passes.size(), 3u);
  // The controller as on a machine: the tuning only, the passes as jobs; the plant on the entry.
  exc::ControllerConfig tuning = exc::parse_tuning(exc::tuning_of_scenario(exc::read_text_file(file), file), file);
  tuning.q_initial = sc.controller.q_initial;
  sc.controller = tuning;
  std::vector<double> bottoms;
  double motion = 0;
  exc::RunOptions opt;
  for (std::size_t k = 0; k < passes.size(); ++k) {
    exc::Contour c;
    const exc::JobBuild b = exc::build_job_contour(passes[k], params().limits.max_path_curvature, c);
    ASSERT_TRUE(b.ok()) << "pass " << k + 1 << ": " << exc::job_result_name(b.result) << " detail " << b.detail;
    motion += c.motion_end();
    bottoms.push_back(passes[k].points[3] * 1e-5);  // waypoint 2's y
    opt.jobs.push_back({0.15 * static_cast<double>(k), passes[k], static_cast<std::uint8_t>(10 + k)});
  }
  EXPECT_DOUBLE_EQ(bottoms[2], -0.65);  // the last pass is the trench itself
  opt.operator_arm_at_s = {0.5};
  opt.operator_arm_contour = 1;
  opt.next_passes = {2, 3};
  sc.duration = std::ceil(0.5 + motion + 2 * (3.0 + opt.pass_confirm_delay_s) + 1.0);
  std::vector<exc::Sample> samples;
  std::vector<exc::ControllerTelemetry> telemetry;
  exc::NodeCounters counters;
  opt.on_sample = [&](const exc::Sample& s) { samples.push_back(s); };
  opt.on_telemetry = [&](const exc::ControllerTelemetry& t) { telemetry.push_back(t); };
  opt.on_finish = [&](const exc::NodeCounters& c, const exc::faults::FaultInjector*) { counters = c; };
  exc::run_lockstep(params(), sc, opt);

  EXPECT_EQ(counters.jobs_accepted, 3u);
  EXPECT_EQ(counters.jobs_refused, 0u);
  EXPECT_EQ(counters.arms, 3u);
  EXPECT_EQ(counters.passes, 2u);
  EXPECT_EQ(counters.approaches, 2u);  // the first pass starts where the machine stands
  EXPECT_EQ(counters.approach_failures, 0u);
  // The passes: from the arm to the first approach, between the approaches, after the last.
  struct Pass {
    std::size_t from = 0, to = 0;
  };
  std::vector<Pass> runs;
  std::size_t k = 0;
  while (k < samples.size() && samples[k].mode != 2) ++k;
  for (Pass p; k < samples.size();) {
    p.from = k;
    while (k < samples.size() && !(samples[k].out.flags & exc::kFlagApproach)) ++k;
    p.to = k;
    runs.push_back(p);
    while (k < samples.size() && (samples[k].out.flags & exc::kFlagApproach)) ++k;
  }
  ASSERT_EQ(runs.size(), 3u);
  const exc::ExcavatorModel model(params());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    double ref_low = 1e9, tip_low = 1e9;
    std::array<double, 3> worst{};
    std::size_t violations = 0;
    for (std::size_t j = runs[i].from; j < runs[i].to; ++j) {
      const exc::Sample& s = samples[j];
      ASSERT_EQ(s.mode, 2) << "pass " << i + 1 << " period " << j;
      ref_low = std::min(ref_low, s.out.control.r_ref.y());
      tip_low = std::min(tip_low, model.forward_kinematics(s.m.q).y());
      for (int c = 0; c < 3; ++c) {
        worst[static_cast<std::size_t>(c)] =
            std::max(worst[static_cast<std::size_t>(c)], std::abs(s.out.control.eps[c]) / s.out.control.bound[c]);
        violations += std::abs(s.out.control.eps[c]) >= s.out.control.bound[c];
      }
    }
    std::printf("pass %zu: %.2f s, reference down to %.4f m, tip to %.4f m; max |eps|/b %.2f %.2f %.2f\n", i + 1,
                static_cast<double>(runs[i].to - runs[i].from) * 1e-3, ref_low, tip_low, worst[0], worst[1], worst[2]);
    EXPECT_EQ(violations, 0u) << "pass " << i + 1;
    EXPECT_NEAR(ref_low, bottoms[i], 1e-6) << "pass " << i + 1;
    EXPECT_NEAR(tip_low, bottoms[i], 3e-3) << "pass " << i + 1;  // within b_n's final 3 mm
  }
  // The last pass ran to its end and came to rest (it was not cut short by the run's end).
  EXPECT_GT(static_cast<double>(runs[2].to - runs[2].from) * 1e-3, motion / 3.0);
  // The bench's per-pass figures (from the telemetry) say the same.
  const auto figures = exc::digging_pass_metrics(telemetry, 1e-3);
  ASSERT_EQ(figures.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(figures[i].duration_s, static_cast<double>(runs[i].to - runs[i].from) * 1e-3, 1e-9) << i;
    EXPECT_NEAR(figures[i].deepest_reference_m, bottoms[i], 1e-6) << i;
    EXPECT_EQ(figures[i].bound_violations, 0u) << i;
  }
}

TEST(Digging, APassDepthThatIsNoWholeNumberOfStepsOrAJobThatIsNoPathIsRefused) {
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/trench_pass.toml", params());
  EXPECT_THROW(exc::digging_passes(*sc.job, 3, 0.100004), std::invalid_argument);
  EXPECT_THROW(exc::digging_passes(*sc.job, 0, 0.1), std::invalid_argument);
  EXPECT_THROW(exc::digging_passes(*sc.job, 17, 0.1), std::invalid_argument);
  const exc::Scenario line = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", params());
  EXPECT_THROW(exc::digging_passes(*line.job, 3, 0.1), std::invalid_argument);
  const auto p = exc::digging_passes(*sc.job, 2, 0.05);
  ASSERT_EQ(p.size(), 2u);
  const auto& w = sc.job->points;  // (2.35, -0.30), (2.00, -0.65), (1.70, -0.65), (1.40, -0.35)
  EXPECT_EQ(p[0].points[3] - w[3], 5000);  // the bottom 0.05 m higher, in 10 um steps
  EXPECT_EQ(p[0].points[5] - w[5], 5000);
  EXPECT_EQ(p[0].points[2] - w[2], 5000);   // up the 45 degree entry wall: 0.05 m towards the entry
  EXPECT_EQ(p[0].points[4] - w[4], -5000);  // and the exit wall
  EXPECT_EQ(p[0].points[0], w[0]);          // entry and exit stay
  EXPECT_EQ(p[0].points[7], w[7]);
  EXPECT_EQ(p[1].points, w);
  EXPECT_EQ(p[1].slot, 2);
  EXPECT_THROW(exc::digging_passes(*sc.job, 9, 0.05), std::invalid_argument);  // 0.4 m up: past the exit wall's 0.30 m
}

}  // namespace
