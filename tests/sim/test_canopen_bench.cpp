// The paper's cases with CiA 406 encoders (the canopen_cia406 profile on every joint,
// docs/devices.md) through the MuJoCo + hydraulics plant, in lockstep, against the native frame
// map's run. The profile's encoders have the native ones' resolution (2^17 counts) and sample at
// the same SYNC instant, so once both runs arm in the same period every sample must be the same
// bit for bit; what the profile changes is the bring-up (72 periods) before the arm. The safety
// option (canopen_cia406_srdo) adds each encoder's SRDO, checked beside TPDO1, and changes nothing.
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

Run run(const std::string& scenario, exc::EncoderProfile profile, double native_arm_at_s) {
  exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  machine.devices.encoder.fill(profile);
  const bool canopen = profile != exc::EncoderProfile::kNative;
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

void expect_same_run(const std::string& scenario, exc::EncoderProfile profile = exc::EncoderProfile::kCanopenCia406,
                     double expected_arm_s = 0.072) {
  SCOPED_TRACE(scenario);
  const Run co = run(scenario, profile, 0);
  // The CANopen run arms in the period its encoders become operational; the native one is armed
  // by the operator in that period.
  std::size_t first = 0;
  while (first < co.samples.size() && co.samples[first].mode != 2) ++first;
  ASSERT_LT(first, co.samples.size()) << "the CANopen run never armed";
  const double arm_at = co.samples[first].m.t;
  EXPECT_NEAR(arm_at, expected_arm_s, 1e-12);
  const Run nat = run(scenario, exc::EncoderProfile::kNative, arm_at);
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
  if (profile == exc::EncoderProfile::kCanopenCia406Srdo) {
    // Three encoders, each a pair every 10 ms from 16.5-17.5 ms after its NMT start, to the end.
    const double t_end = co.samples.back().m.t;
    EXPECT_GE(co.counters.srdo_pairs, 3u * static_cast<std::uint64_t>((t_end - expected_arm_s - 0.02) / 0.01));
    EXPECT_LE(co.counters.srdo_pairs, 3u * static_cast<std::uint64_t>(t_end / 0.01));
    std::printf("%s: %llu valid SRDO pairs, none failed\n", scenario.c_str(),
                static_cast<unsigned long long>(co.counters.srdo_pairs));
  } else {
    EXPECT_EQ(co.counters.srdo_pairs, 0u);
  }
  std::printf("%s with %s encoders: armed at %.3f s; max |eps| %.4f / %.4f mm / %.6f rad, the same bits as the "
              "native run armed then\n",
              scenario.c_str(), exc::encoder_profile_name(profile), arm_at, co.summary.max_abs_eps[0] * 1e3,
              co.summary.max_abs_eps[1] * 1e3,
              co.summary.max_abs_eps[2]);
}

TEST(CanopenBench, Case1WithCia406EncodersIsTheNativeRunArmedAtTheSamePeriod) { expect_same_run("case1_horizontal"); }
TEST(CanopenBench, Case2WithCia406EncodersIsTheNativeRunArmedAtTheSamePeriod) { expect_same_run("case2_slope45"); }
// The safety option checks the position twice and changes none of it: the same bits once armed,
// in the same period (the two uploads of the signature and the valid flag take two periods of the
// wait for the encoders' first operational heartbeat).
TEST(CanopenBench, Case1WithSrdoEncodersIsTheNativeRunArmedAtTheSamePeriod) {
  expect_same_run("case1_horizontal", exc::EncoderProfile::kCanopenCia406Srdo);
}

}  // namespace
