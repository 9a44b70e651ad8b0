// The paper's cases with CiA 406 encoders (the canopen_cia406 profile on every joint,
// docs/devices.md) through the MuJoCo + hydraulics plant, in lockstep, against the native frame
// map's run. The profile's encoders have the native ones' resolution (2^17 counts) and sample at
// the same SYNC instant, so once both runs arm in the same period every sample must be the same
// bit for bit; what the profile changes is the bring-up (72 periods) before the arm.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "machine_params/machine_params_toml.hpp"
#include "sim/lockstep/lockstep_runner.hpp"

namespace {

struct Run {
  exc::RunSummary summary;
  std::vector<exc::Sample> samples;
  exc::NodeCounters counters;
};

Run run(const std::string& scenario, bool canopen, double native_arm_at_s) {
  exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  if (canopen) machine.devices.encoder.fill(exc::EncoderProfile::kCanopenCia406);
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/" + scenario + ".toml", machine);
  exc::RunOptions opt;
  if (!canopen) {
    opt.arm_at_start = false;
    opt.operator_arm_at_s = {native_arm_at_s};
  }
  Run r;
  opt.on_sample = [&](const exc::Sample& s) { r.samples.push_back(s); };
  opt.on_finish = [&](const exc::NodeCounters& c, const exc::faults::FaultInjector*) { r.counters = c; };
  r.summary = exc::run_lockstep(machine, sc, opt);
  return r;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_run(const std::string& scenario) {
  SCOPED_TRACE(scenario);
  const Run co = run(scenario, true, 0);
  // The CANopen run arms in the period its encoders become operational; the native one is armed
  // by the operator in that period.
  std::size_t first = 0;
  while (first < co.samples.size() && co.samples[first].mode != 2) ++first;
  ASSERT_LT(first, co.samples.size()) << "the CANopen run never armed";
  const double arm_at = co.samples[first].m.t;
  EXPECT_NEAR(arm_at, 0.072, 1e-12);
  const Run nat = run(scenario, false, arm_at);
  ASSERT_EQ(co.samples.size(), nat.samples.size());
  std::size_t differing = 0;
  for (std::size_t k = first; k < co.samples.size(); ++k) {
    const exc::Sample& a = co.samples[k];
    const exc::Sample& b = nat.samples[k];
    bool same = a.mode == b.mode;
    for (int j = 0; j < 3; ++j)
      same = same && same_bits(a.m.q[j], b.m.q[j]) && same_bits(a.out.spool[j], b.out.spool[j]) &&
             same_bits(a.m.p_cap[j], b.m.p_cap[j]);
    if (!same && differing++ == 0) ADD_FAILURE() << "the first differing sample: period " << k;
  }
  EXPECT_EQ(differing, 0u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(same_bits(co.summary.max_abs_eps[static_cast<std::size_t>(i)], nat.summary.max_abs_eps[static_cast<std::size_t>(i)]));
    EXPECT_EQ(co.summary.bound_violations[static_cast<std::size_t>(i)], 0u);
  }
  EXPECT_FALSE(co.summary.safe);
  EXPECT_EQ(co.counters.rejected_total, 0u);
  EXPECT_EQ(co.counters.late_answers, 0u);
  std::printf("%s with CiA 406 encoders: armed at %.3f s; max |eps| %.4f / %.4f mm / %.6f rad, the same bits as the "
              "native run armed then\n",
              scenario.c_str(), arm_at, co.summary.max_abs_eps[0] * 1e3, co.summary.max_abs_eps[1] * 1e3,
              co.summary.max_abs_eps[2]);
}

TEST(CanopenBench, Case1WithCia406EncodersIsTheNativeRunArmedAtTheSamePeriod) { expect_same_run("case1_horizontal"); }
TEST(CanopenBench, Case2WithCia406EncodersIsTheNativeRunArmedAtTheSamePeriod) { expect_same_run("case2_slope45"); }

}  // namespace
