// The IEC 61784-3 black-channel error classes on the bench (the in-process runner: the same
// controller and plant nodes and the same encoded frames as over the bus, with the bench's fault
// injector between the plant and the bus, deterministic): for each class, below its tolerance
// the error is detected and counted and Case 1 keeps every bound for the whole run; above it the
// controller is in the safe state within the stated number of periods of the onset, with neutral
// valves from the detecting period on.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <string>

#include "protocol/dbc.hpp"
#include "sim/faults/fault_rules.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"
#include "firmware/supervisor/supervisor.hpp"

namespace {

using exc::Fault;
using exc::protocol::Reject;

struct Outcome {
  exc::RunSummary s;
  exc::NodeCounters node;
  std::vector<exc::faults::RuleCounters> rules;
  double last_nonzero_spool_t = -1;  // s, the last period with a spool command not neutral
  std::uint64_t blackbox_lines = 0;
};

const exc::MachineParams& machine() {
  static const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  return m;
}

Outcome run(const std::vector<std::string>& rules, double duration, const std::string& blackbox = {}) {
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", machine(), "proposed");
  sc.duration = duration;
  sc.settle_window = std::min(sc.settle_window, duration);
  exc::RunOptions o;
  for (const auto& r : rules) o.faults.push_back(exc::faults::parse_fault_rule(r, dbc));
  o.blackbox_path = blackbox;
  Outcome out;
  o.on_sample = [&](const exc::Sample& smp) {
    if (smp.out.spool.cwiseAbs().maxCoeff() > 0.0) out.last_nonzero_spool_t = smp.m.t;
  };
  o.on_finish = [&](const exc::NodeCounters& c, const exc::faults::FaultInjector* inj) {
    out.node = c;
    if (inj)
      for (std::size_t i = 0; i < o.faults.size(); ++i) out.rules.push_back(inj->counters(i));
  };
  out.s = exc::run_lockstep(machine(), sc, o);
  if (!blackbox.empty()) {
    std::ifstream in(blackbox);
    for (std::string line; std::getline(in, line);) ++out.blackbox_lines;
  }
  return out;
}

std::uint64_t rejected(const Outcome& o, Reject r) { return o.node.rejected[static_cast<std::size_t>(r)]; }

void expect_tolerated(const Outcome& o, const char* what) {
  EXPECT_FALSE(o.s.safe) << what << ": safe at " << o.s.safe_at_s << " s, first fault "
                         << (o.s.first_fault ? exc::fault_name(static_cast<Fault>(o.s.first_fault - 1)) : "none");
  EXPECT_EQ(o.s.unarmed_cycles, 0u) << what;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(o.s.bound_violations[static_cast<std::size_t>(i)], 0u) << what << " channel " << i;
  std::printf("%s: tolerated; max |eps| n %.3f mm, t %.3f mm, phi %.4f rad\n", what, o.s.max_abs_eps[0] * 1e3,
              o.s.max_abs_eps[1] * 1e3, o.s.max_abs_eps[2]);
}

// Onset at 1 s: safe with one of the expected faults within `periods` of it, and no valve command
// other than neutral from the detecting period on.
void expect_safe(const Outcome& o, const std::set<Fault>& first, int periods, const char* what) {
  ASSERT_TRUE(o.s.safe) << what;
  const Fault f = static_cast<Fault>(o.s.first_fault - 1);
  EXPECT_TRUE(first.count(f)) << what << ": first fault " << exc::fault_name(f);
  const double after = o.s.safe_at_s - 1.0;
  EXPECT_GE(after, 0.0) << what;
  EXPECT_LE(after, periods * 1e-3 + 1e-9) << what;
  EXPECT_LT(o.last_nonzero_spool_t, o.s.safe_at_s) << what << ": a valve command after the fault";
  std::printf("%s: safe %.0f periods after the onset (first fault %s); the last non-neutral command was "
              "%.0f period(s) before the detecting one\n",
              what, after * 1e3, exc::fault_name(f), std::round((o.s.safe_at_s - o.last_nonzero_spool_t) * 1e3));
}

int timeout() { return machine().supervisor.input_timeout_periods; }
int e2e_max() { return machine().supervisor.e2e_max_errors; }

TEST(FaultClasses, Loss) {
  const Outcome low = run({"ENC_ARM:drop,p=0.01"}, 10.0);
  ASSERT_EQ(low.rules.size(), 1u);
  EXPECT_GT(low.rules[0].dropped, 50u);
  // Each loss one predicted period (two in a row: the next frame's counter is 3 ahead, beyond the
  // one loss tolerated, so it goes too).
  EXPECT_GE(low.node.incomplete_cycles, low.rules[0].dropped);
  EXPECT_LT(low.node.incomplete_cycles, low.rules[0].dropped * 12 / 10);
  expect_tolerated(low, "loss 1 % (ENC_ARM)");
  // The arm encoder gone from 1 s: silent for input_timeout_periods -> fault in that period.
  expect_safe(run({"ENC_ARM:drop,from_s=1"}, 2.0), {Fault::kEncArmTimeout}, timeout(), "loss from 1 s");
}

TEST(FaultClasses, Repetition) {
  const Outcome low = run({"ENC_BOOM:duplicate,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].duplicated, 50u);
  EXPECT_EQ(rejected(low, Reject::kRepeatedCounter), low.rules[0].duplicated);
  expect_tolerated(low, "repetition 1 % (ENC_BOOM)");
  // Every frame twice: one repeated counter per period; the window's tolerance is passed on the
  // (e2e_max + 1)-th.
  expect_safe(run({"ENC_BOOM:duplicate,from_s=1"}, 2.0), {Fault::kE2eErrors}, e2e_max() + 1, "repetition from 1 s");
}

TEST(FaultClasses, WrongSequence) {
  const Outcome low = run({"VALVE_STATUS:reorder,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].reordered, 50u);
  // The held status arrives after the next one: its counter is behind, an old frame, not used.
  EXPECT_EQ(rejected(low, Reject::kRepeatedCounter), low.rules[0].reordered);
  expect_tolerated(low, "wrong sequence 1 % (VALVE_STATUS)");
  // Every status swapped with the next: one old frame (and one missing period) every second
  // period, so the window passes its tolerance after 2 (e2e_max + 1) periods.
  expect_safe(run({"VALVE_STATUS:reorder,from_s=1"}, 2.0), {Fault::kValveStatusTimeout, Fault::kE2eErrors},
              2 * (e2e_max() + 1), "wrong sequence from 1 s");
}

TEST(FaultClasses, Corruption) {
  const Outcome low = run({"ENC_BUCKET:corrupt,bits=1,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].corrupted, 50u);
  EXPECT_EQ(rejected(low, Reject::kBadCrc), low.rules[0].corrupted);  // CRC8 finds every 1-bit error
  expect_tolerated(low, "corruption 1 % (ENC_BUCKET)");
  // Half the bucket's frames corrupted: the window passes its tolerance (or the encoder is lost
  // for input_timeout_periods in a row first).
  expect_safe(run({"ENC_BUCKET:corrupt,bits=3,p=0.5,from_s=1"}, 2.0), {Fault::kE2eErrors, Fault::kEncBucketTimeout},
              4 * (e2e_max() + 1), "corruption 50 % from 1 s");
}

TEST(FaultClasses, Delay) {
  const Outcome low = run({"ENC_BOOM:delay,ms=3,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].delayed, 50u);
  // A delayed answer arrives after newer ones: its counter is behind, an old frame, not used.
  EXPECT_EQ(rejected(low, Reject::kRepeatedCounter), low.rules[0].delayed);
  expect_tolerated(low, "delay 3 ms, 1 % (ENC_BOOM)");
  // Every boom answer 3 ms late: in order, so the alive counters look right, but each answers the
  // SYNC of 3 periods before: recognised by its SyncCycle and not used, so the boom is silent.
  const Outcome high = run({"ENC_BOOM:delay,ms=3,from_s=1"}, 2.0);
  EXPECT_GT(high.node.late_answers, 0u);
  expect_safe(high, {Fault::kEncBoomTimeout}, timeout(), "delay 3 ms from 1 s");
}

TEST(FaultClasses, Masquerade) {
  const Outcome low = run({"ENC_ARM:masquerade,as=ENC_BOOM,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].masqueraded, 50u);
  // ENC_ARM's payload under ENC_BOOM's id: the data ID in the CRC differs.
  EXPECT_EQ(rejected(low, Reject::kBadCrc), low.rules[0].masqueraded);
  expect_tolerated(low, "masquerade 1 % (ENC_ARM as ENC_BOOM)");
  expect_safe(run({"ENC_ARM:masquerade,as=ENC_BOOM,from_s=1"}, 2.0), {Fault::kE2eErrors}, e2e_max() + 1,
              "masquerade from 1 s");
}

TEST(FaultClasses, Insertion) {
  // A babbling node: ENC_BOOM-id frames with a wrong CRC, 0.05 per ms (5 in a window of 100).
  const Outcome low = run({"ENC_BOOM:flood,per_ms=0.05"}, 10.0);
  EXPECT_GT(low.rules[0].flooded, 400u);
  EXPECT_EQ(rejected(low, Reject::kBadCrc), low.rules[0].flooded);
  expect_tolerated(low, "insertion 0.05 frames/ms (ENC_BOOM id)");
  expect_safe(run({"ENC_BOOM:flood,per_ms=2,from_s=1"}, 2.0), {Fault::kE2eErrors}, e2e_max() / 2 + 2,
              "insertion 2 frames/ms from 1 s");
}

TEST(FaultClasses, StaleReplay) {
  const Outcome low = run({"ENC_BUCKET:stale,age=5,p=0.01"}, 10.0);
  EXPECT_GT(low.rules[0].stale, 50u);
  EXPECT_EQ(rejected(low, Reject::kRepeatedCounter), low.rules[0].stale);  // 5 frames old: behind, not used
  expect_tolerated(low, "stale replay 1 % (ENC_BUCKET, 5 frames old)");
  expect_safe(run({"ENC_BUCKET:stale,age=5,from_s=1"}, 2.0), {Fault::kEncBucketTimeout, Fault::kE2eErrors},
              timeout(), "stale replay from 1 s");
}

// The controller's black box of a faulted run is complete: every frame the controller received
// (good or rejected) and every frame it sent is a line of the log.
TEST(FaultClasses, TheBlackBoxOfAFaultedRunIsComplete) {
  const std::string path = ::testing::TempDir() + "fault_classes_blackbox.log";
  const Outcome o = run({"ENC_BOOM:corrupt,p=0.05", "ENC_ARM:drop,p=0.02", "ENC_BUCKET:duplicate,from_s=1.5"}, 2.0, path);
  ASSERT_TRUE(o.s.safe);
  const std::uint64_t periods = o.s.cycles;
  // SYNC, VALVE_CMD, CTRL_STATUS; CTRL_TELEMETRY every 10th, CTRL_REJECTS every 100th
  const std::uint64_t sent = periods * 3 + (periods + 9) / 10 + (periods + 99) / 100;
  EXPECT_EQ(o.blackbox_lines, o.node.frames_in + sent);
  EXPECT_EQ(rejected(o, Reject::kBadCrc), o.rules[0].corrupted);
  std::remove(path.c_str());
}

}  // namespace
