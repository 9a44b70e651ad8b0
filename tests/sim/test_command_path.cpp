// Every IEC 61784-3 error class in both directions, through the real nodes: the in-process runner
// (the controller node, the plant with its valve driver, the bench's fault injector on the plant's
// port, every frame encoded as on the bus, deterministic). For each class and direction the test
// asserts what happens with exact numbers: the period the controller goes safe in, and the plant
// time from which the valve driver drives the spools to neutral (plant steps of 0.1 ms), counted
// from the onset at 1 s. The table these numbers make is docs/safety.md's.
//
// In-process timing: the command the controller computes in period k reaches the driver before
// SYNC k+1 and acts from t_k on; so a fault the controller finds in period k puts the spools to
// neutral at t_k, and a driver that stops hearing fresh commands after the one of period k-1
// trips at t_(k-1) + 3 ms + one plant step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "protocol/dbc.hpp"
#include "sim/faults/fault_rules.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"
#include "firmware/supervisor/supervisor.hpp"

namespace {

using exc::Fault;
using exc::protocol::CommandCount;

constexpr double kOnset = 1.0;  // s
constexpr double kStep = 1e-4;  // s, plant step

const exc::MachineParams& machine() {
  static const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  return m;
}

struct Outcome {
  exc::RunSummary s;
  exc::NodeCounters node;
  exc::DriverOutcome driver;
  std::vector<exc::faults::RuleCounters> rules;
  double last_driven_t = -1;   // s, the last sample with the driver's spools not neutral
  double first_driven_after = -1;  // s, the first such sample after `watch_from` (-1: none)
  double watch_from = 1e9;
  double min_ref_norm_not_armed = 1e9;  // m, the smallest |r_ref| (x, y) the telemetry gave while not armed
};

struct Case {
  Case(std::vector<std::string> r = {}, double d = 1.3, exc::RunOptions e = {}, double w = 1e9)
      : rules(std::move(r)), duration(d), extra(std::move(e)), watch_from(w) {}
  std::vector<std::string> rules;
  double duration;
  exc::RunOptions extra;
  double watch_from;
};

Outcome run(const Case& c) {
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", machine(), "proposed");
  sc.duration = c.duration;
  sc.settle_window = std::min(sc.settle_window, c.duration);
  exc::RunOptions o = c.extra;
  for (const auto& r : c.rules) o.faults.push_back(exc::faults::parse_fault_rule(r, dbc));
  Outcome out;
  out.watch_from = c.watch_from;
  o.on_sample = [&](const exc::Sample& smp) {
    if (smp.mode != static_cast<std::uint8_t>(exc::NodeMode::kArmed))
      out.min_ref_norm_not_armed = std::min(out.min_ref_norm_not_armed, smp.out.control.r_ref.head<2>().norm());
    if (smp.valve_driven.cwiseAbs().maxCoeff() > 0.0) {
      out.last_driven_t = smp.m.t;
      if (smp.m.t >= out.watch_from && out.first_driven_after < 0) out.first_driven_after = smp.m.t;
    }
  };
  o.on_finish = [&](const exc::NodeCounters& n, const exc::faults::FaultInjector* inj) {
    out.node = n;
    if (inj)
      for (std::size_t i = 0; i < o.faults.size(); ++i) out.rules.push_back(inj->counters(i));
  };
  o.on_driver = [&](const exc::DriverOutcome& d) { out.driver = d; };
  out.s = exc::run_lockstep(machine(), sc, o);
  return out;
}

// Plant steps from the onset to the driver's neutral (exact integers).
long steps_to_neutral(const Outcome& o) { return std::lround((o.driver.neutral_since_s - kOnset) / kStep); }
long periods_to_safe(const Outcome& o) { return std::lround((o.s.safe_at_s - kOnset) / 1e-3); }

void report(const char* what, const Outcome& o) {
  char neutral[32] = "not neutral at the end";
  if (o.driver.neutral_since_s >= 0)
    std::snprintf(neutral, sizeof neutral, "from +%.1f ms", (o.driver.neutral_since_s - kOnset) * 1e3);
  std::printf("%-44s safe %s (%s) at +%ld periods; driver neutral %s (%s), trips %llu, stale %llu, "
              "inserted %llu\n",
              what, o.s.safe ? "yes" : "no",
              o.s.first_fault ? exc::fault_name(static_cast<Fault>(o.s.first_fault - 1)) : "none",
              o.s.safe ? periods_to_safe(o) : -1L, neutral,
              o.driver.latched ? "latched" : "not latched", static_cast<unsigned long long>(o.driver.trips),
              static_cast<unsigned long long>(o.driver.counts[static_cast<std::size_t>(CommandCount::kStale)]),
              static_cast<unsigned long long>(o.driver.counts[static_cast<std::size_t>(CommandCount::kInserted)]));
}

// The controller safe with `first` in period onset + `periods`, and the spools neutral at the
// plant from the same instant (the detecting period's command) or earlier, to the plant step.
void expect_safe(const Outcome& o, const std::set<Fault>& first, long periods, long neutral_steps, const char* what,
                 long max_neutral_steps = 30) {
  report(what, o);
  ASSERT_TRUE(o.s.safe) << what;
  EXPECT_TRUE(first.count(static_cast<Fault>(o.s.first_fault - 1)))
      << what << ": first fault " << exc::fault_name(static_cast<Fault>(o.s.first_fault - 1));
  EXPECT_EQ(periods_to_safe(o), periods) << what;
  EXPECT_EQ(steps_to_neutral(o), neutral_steps) << what;
  EXPECT_LE(neutral_steps, max_neutral_steps) << what << ": within its stated periods";
  EXPECT_LT(o.last_driven_t, kOnset + static_cast<double>(neutral_steps) * kStep + 1e-9) << what << ": a spool driven after neutral";
}

void expect_tolerated(const Outcome& o, const char* what) {
  report(what, o);
  EXPECT_FALSE(o.s.safe) << what;
  EXPECT_EQ(o.driver.trips, 0u) << what;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(o.s.bound_violations[static_cast<std::size_t>(i)], 0u) << what << " channel " << i;
}

std::uint64_t driver_count(const Outcome& o, CommandCount c) { return o.driver.counts[static_cast<std::size_t>(c)]; }

// The driver's trip after commands stop being fresh from the onset: the last acted on is the
// command of period 999 (acting from t_999); the first step beyond 3 ms after it trips.
constexpr long kTripSteps = 21;  // t_999 + 3.1 ms = onset + 2.1 ms
// ...and the controller reads the latch in the status of SYNC 1003 (sampled after the trip).
constexpr long kTripSeenPeriods = 3;

// ---------------------------------------------------------------------------------------------
// Controller -> valve driver

TEST(CommandPath, LossOfCommands) {
  expect_safe(run({{"VALVE_CMD:drop,from_s=1"}}), {Fault::kValveDriverFault}, kTripSeenPeriods, kTripSteps,
              "VALVE_CMD loss from 1 s");
  // Two in a row are bridged (the driver holds the last for up to 3 periods).
  const Outcome two = run({{"VALVE_CMD:drop,from_s=1,to_s=1.0015"}, 1.5});
  expect_tolerated(two, "VALVE_CMD two lost");
}

// Below the tolerance: 1 % of the commands lost, corrupted, repeated or delayed by 2 ms (stale)
// for 10 s: each such command is not acted on and counted, the driver bridges it with the last
// one, never trips, and every bound is kept.
TEST(CommandPath, OnePercentIsToleratedAndCounted) {
  const auto stale_or_old = [](const Outcome& o) {
    return driver_count(o, CommandCount::kStale) + driver_count(o, CommandCount::kRepeated);
  };
  {
    const Outcome o = run({{"VALVE_CMD:drop,p=0.01"}, 10.0});
    expect_tolerated(o, "VALVE_CMD loss 1 %");
    EXPECT_GT(o.rules[0].dropped, 50u);
    EXPECT_EQ(o.driver.acted, o.rules[0].seen - o.rules[0].dropped);
  }
  {
    const Outcome o = run({{"VALVE_CMD:corrupt,bits=2,p=0.01"}, 10.0});
    expect_tolerated(o, "VALVE_CMD corruption 1 %");
    EXPECT_GT(o.rules[0].corrupted, 50u);
    EXPECT_EQ(driver_count(o, CommandCount::kBadCrc), o.rules[0].corrupted);
    EXPECT_EQ(o.driver.acted, o.rules[0].seen - o.rules[0].corrupted);
  }
  {
    const Outcome o = run({{"VALVE_CMD:duplicate,p=0.01"}, 10.0});
    expect_tolerated(o, "VALVE_CMD repetition 1 %");
    EXPECT_EQ(driver_count(o, CommandCount::kRepeated), o.rules[0].duplicated);
    EXPECT_EQ(o.driver.acted, o.rules[0].seen);
  }
  {
    // A command 2 ms late comes behind newer ones: stale by its SyncCycle or old by its counter.
    const Outcome o = run({{"VALVE_CMD:delay,ms=2,p=0.01"}, 10.0});
    expect_tolerated(o, "VALVE_CMD delay 2 ms, 1 %");
    EXPECT_GT(o.rules[0].delayed, 50u);
    EXPECT_EQ(stale_or_old(o), o.rules[0].delayed);
    EXPECT_EQ(o.driver.acted, o.rules[0].seen - o.rules[0].delayed);
  }
}

TEST(CommandPath, StaleCommands) {
  for (unsigned age = 1; age <= 14; ++age) {
    const std::string rule = "VALVE_CMD:stale,age=" + std::to_string(age) + ",from_s=1";
    const Outcome o = run({{rule}});
    // Age 1: the command of the period before, still fresh for the driver only when it comes after
    // the next SYNC; here it comes before it, so it names the SYNC before the latest: acted on,
    // a period late (the controller sees the driver's last command one period older: tolerated).
    if (age == 1) {
      expect_tolerated(o, rule.c_str());
      EXPECT_EQ(driver_count(o, CommandCount::kStale), 0u);
      continue;
    }
    expect_safe(o, {Fault::kValveDriverFault}, kTripSeenPeriods, kTripSteps, rule.c_str());
    EXPECT_GT(driver_count(o, CommandCount::kStale) + driver_count(o, CommandCount::kRepeated), 0u) << rule;
  }
}

TEST(CommandPath, DelayedCommands) {
  // 1 ms: every command reaches the driver after the next SYNC: one period late, still fresh.
  expect_tolerated(run({{"VALVE_CMD:delay,ms=1,from_s=1"}}), "VALVE_CMD delayed 1 ms");
  for (const char* ms : {"2", "5"}) {
    const std::string rule = std::string("VALVE_CMD:delay,ms=") + ms + ",from_s=1";
    const Outcome o = run({{rule}});
    expect_safe(o, {Fault::kValveDriverFault}, kTripSeenPeriods, kTripSteps, rule.c_str());
    EXPECT_GT(driver_count(o, CommandCount::kStale), 0u) << rule;
  }
}

TEST(CommandPath, RepeatedCommandsAreCountedNeverActedOnTwice) {
  const Outcome o = run({{"VALVE_CMD:duplicate,from_s=1"}});
  expect_tolerated(o, "VALVE_CMD repeated from 1 s");
  EXPECT_EQ(driver_count(o, CommandCount::kRepeated), o.rules[0].duplicated);
}

TEST(CommandPath, WrongSequence) {
  const Outcome o = run({{"VALVE_CMD:reorder,from_s=1"}});
  expect_tolerated(o, "VALVE_CMD reordered from 1 s");
  // Each held command arrives behind the next one: older than the last acted on, never acted on
  // (the one held at the end of the run is never delivered).
  const std::uint64_t undelivered = o.rules[0].seen - o.rules[0].delivered;
  EXPECT_EQ(driver_count(o, CommandCount::kStale) + driver_count(o, CommandCount::kRepeated) +
                driver_count(o, CommandCount::kWrongSequence),
            o.rules[0].reordered - undelivered);
  EXPECT_EQ(o.driver.acted, o.rules[0].seen - o.rules[0].reordered);
}

TEST(CommandPath, CorruptedCommands) {
  for (unsigned bits = 1; bits <= 4; ++bits) {
    const std::string rule = "VALVE_CMD:corrupt,bits=" + std::to_string(bits) + ",from_s=1";
    const Outcome o = run({{rule}});
    expect_safe(o, {Fault::kValveDriverFault}, kTripSeenPeriods, kTripSteps, rule.c_str());
    EXPECT_EQ(driver_count(o, CommandCount::kBadCrc), o.rules[0].corrupted) << rule;  // every one found
  }
}

TEST(CommandPath, InsertedCommandsWithAValidCrcLatchTheDriverAtOnce) {
  const Outcome o = run({{"VALVE_CMD:insert,from_s=1"}});
  // The copy comes right behind the command of period 1000 (acting from t_1000): latched at once.
  expect_safe(o, {Fault::kValveDriverFault}, 1, 0, "VALVE_CMD valid-CRC insertion from 1 s");
  EXPECT_TRUE(o.driver.latched);
  EXPECT_EQ(driver_count(o, CommandCount::kInserted), 1u);
}

TEST(CommandPath, InsertionWithABadCrcAndMasqueradeAreNeverActedOn) {
  const Outcome flood = run({{"VALVE_CMD:flood,per_ms=2,from_s=1"}});
  expect_tolerated(flood, "VALVE_CMD bad-CRC flood 2/ms");
  EXPECT_EQ(driver_count(flood, CommandCount::kBadCrc), flood.rules[0].flooded);
  // Another message's frame under VALVE_CMD's id (the only other frame the driver receives is the
  // classic SYNC: refused by its format).
  const Outcome masq = run({{"SYNC:masquerade,as=VALVE_CMD,from_s=1"}});
  expect_tolerated(masq, "SYNC masquerading as VALVE_CMD");
  EXPECT_EQ(driver_count(masq, CommandCount::kInvalid), masq.rules[0].masqueraded);
}

TEST(CommandPath, AControllerStallTripsTheDriverAndIsAFault) {
  exc::RunOptions o;
  o.controller_stall_at_s = kOnset;
  o.controller_stall_periods = 3;
  // Periods 1000-1002 do not run: the driver trips at t_999 + 3.1 ms while the plant catches up;
  // the controller's next period (1003) sees three missed periods.
  expect_safe(run({{}, 1.3, o}), {Fault::kControllerStall, Fault::kValveDriverFault}, 3, kTripSteps,
              "controller stall of 3 periods");
  o.controller_stall_periods = 2;
  expect_tolerated(run({{}, 1.3, o}), "controller stall of 2 periods");
}

// ---------------------------------------------------------------------------------------------
// Sensor nodes -> controller (answers to SYNC k are read in period k: a fault found there puts
// the spools to neutral at t_k)

TEST(AnswerPath, LossDelayStaleAndCorruptionOfEveryAnswerTimeOutIn3Periods) {
  const int n = machine().supervisor.input_timeout_periods;
  // The answers of SYNC 1000 and 1001 missing are bridged; 1002 is the third period: the fault.
  for (const char* rule : {"ENC_ARM:drop,from_s=1", "ENC_ARM:delay,ms=1,from_s=1", "ENC_ARM:delay,ms=2,from_s=1",
                           "ENC_ARM:delay,ms=5,from_s=1", "ENC_ARM:corrupt,bits=1,from_s=1", "ENC_ARM:corrupt,bits=2,from_s=1",
                           "ENC_ARM:corrupt,bits=3,from_s=1", "ENC_ARM:corrupt,bits=4,from_s=1"}) {
    const Outcome o = run({{rule}});
    expect_safe(o, {Fault::kEncArmTimeout}, n - 1, (n - 1) * 10, rule);
  }
  for (unsigned age = 1; age <= 14; ++age) {
    const std::string rule = "ENC_ARM:stale,age=" + std::to_string(age) + ",from_s=1";
    expect_safe(run({{rule}}), {Fault::kEncArmTimeout}, n - 1, (n - 1) * 10, rule.c_str());
  }
  const Outcome v = run({{"VALVE_STATUS:drop,from_s=1"}});
  expect_safe(v, {Fault::kValveStatusTimeout}, n - 1, (n - 1) * 10, "VALVE_STATUS loss from 1 s");
}

TEST(AnswerPath, ValidCrcInsertionIsAFaultInItsPeriod) {
  for (const char* rule : {"ENC_BOOM:insert,from_s=1", "VALVE_STATUS:insert,from_s=1"}) {
    const Outcome o = run({{rule}});
    expect_safe(o, {Fault::kInsertedFrame}, 0, 0, rule);
    EXPECT_EQ(o.node.inserted_answers, o.rules[0].inserted) << rule;  // every copy recognised
  }
}

TEST(AnswerPath, RepetitionIsCountedAndNeverUsed) {
  const Outcome o = run({{"ENC_BOOM:duplicate,from_s=1"}, 1.05});
  report("ENC_BOOM repeated from 1 s (the E2E window judges the rate)", o);
  EXPECT_EQ(o.node.rejected[static_cast<std::size_t>(exc::protocol::Reject::kRepeatedCounter)], o.rules[0].duplicated);
  EXPECT_EQ(o.node.inserted_answers, 0u);  // a repetition is not a second sender
}

// The classes a single frame cannot tell from the tolerated rate (the E2E window: more than
// e2e_max_errors rejects in e2e_window_periods): each such frame is refused and never used, and the
// spools go neutral at the plant in the period the window passes its tolerance, counted exactly.
TEST(AnswerPath, RateJudgedClassesStopWhenTheWindowPassesItsTolerance) {
  const long e2e_max = static_cast<long>(machine().supervisor.e2e_max_errors);
  const long window = static_cast<long>(machine().supervisor.e2e_window_periods);
  struct RateCase {
    const char* rule;
    long first_period;        // periods after the onset of the first refused frame
    long rejects_per_period;  // frames refused each period from then on
    Fault fault;
  };
  // A repeated or masquerading frame comes right behind the onset period's own; the flood's first
  // frame half a period after the onset, so it is read in the period after. The window passes
  // e2e_max in the period whose running count first exceeds it.
  for (const RateCase& c : {RateCase{"ENC_BOOM:flood,per_ms=2,from_s=1", 1, 2, Fault::kE2eErrors},
                            RateCase{"ENC_ARM:masquerade,as=ENC_BOOM,from_s=1", 0, 1, Fault::kE2eErrors},
                            RateCase{"ENC_BOOM:duplicate,from_s=1", 0, 1, Fault::kE2eErrors}}) {
    const long over = e2e_max + 1;
    const long periods = c.first_period + (over + c.rejects_per_period - 1) / c.rejects_per_period - 1;
    ASSERT_LT(periods, window);
    const Outcome o = run({{c.rule}});
    expect_safe(o, {c.fault}, periods, periods * 10, c.rule, window * 10);
    EXPECT_EQ(o.node.inserted_answers, 0u) << c.rule;  // refused by CRC or counter, not a second sender
  }
  // Every status swapped with the next: the held one arrives behind its successor, in the period
  // after its own, and is refused as old; one reject every second period from onset + 1.
  const Outcome w = run({{"VALVE_STATUS:reorder,from_s=1"}});
  const long periods = 1 + 2 * e2e_max;
  expect_safe(w, {Fault::kE2eErrors}, periods, periods * 10, "VALVE_STATUS:reorder,from_s=1", window * 10);
}

// ---------------------------------------------------------------------------------------------
// The latch: after a trip, no spool moves until the operator re-arms and the controller resets
// the driver (an arm sent from the operator node at 1.5 s: heartbeat, then arm).

TEST(Latch, NoSpoolMovesAfterATripUntilReArmAndReset) {
  Case c;
  c.rules = {"VALVE_CMD:drop,from_s=1,to_s=1.005"};  // five lost: the driver trips, then commands come back
  c.duration = 1.8;
  // A sample shows what the driver drives at its period's end: the trip (onset + 2.1 ms) first
  // shows at 1.003 s, a command of period k from sample k + 1 on.
  c.watch_from = kOnset + 3e-3;
  c.extra.operator_arm_at_s = {1.5};
  const Outcome o = run(c);
  report("VALVE_CMD lost for 5 ms, re-armed at 1.5 s", o);
  EXPECT_EQ(o.driver.trips, 1u);
  EXPECT_EQ(o.driver.resets, 2u);  // the first arm's and the re-arm's
  // Nothing moved from the trip to the re-arm: the first driven sample after the trip shows the
  // re-arm period's command (it carries the reset).
  EXPECT_NEAR(o.first_driven_after, 1.501, 1e-9);
  EXPECT_FALSE(o.driver.latched);
  // Without the re-arm the spools stay neutral to the end.
  Case no;
  no.rules = c.rules;
  no.duration = 1.8;
  no.watch_from = kOnset + 3e-3;
  const Outcome n = run(no);
  EXPECT_LT(n.first_driven_after, 0.0);
  EXPECT_TRUE(n.driver.latched);
  EXPECT_EQ(steps_to_neutral(n), kTripSteps);
  // True metrics after the stop: the periods from the safe state (1.003 s) to the end (1.799 s)
  // are not controlled and left out of the statistics; the telemetry keeps the reference the run
  // was following (about 2 m from the base), never a zero one.
  EXPECT_EQ(n.s.uncontrolled_cycles, 1799u - 1003u + 1u);
  EXPECT_GT(n.min_ref_norm_not_armed, 1.0);
  EXPECT_LT(n.s.max_abs_eps[0], 3e-3);  // the controlled periods' normal error, inside its bound
}

// The operator's link: heartbeat lost, emergency stop.
TEST(OperatorLink, HeartbeatLostAndEmergencyStop) {
  exc::RunOptions silent;
  silent.operator_silent_from_s = kOnset;
  const Outcome h = run({{}, 1.4, silent});
  report("operator heartbeat stops at 1 s", h);
  ASSERT_TRUE(h.s.safe);
  EXPECT_EQ(h.s.first_fault, static_cast<std::uint8_t>(Fault::kOperatorHeartbeat) + 1);
  // The last heartbeat was sent in period 1000 - 50 = 950 (every 50 periods); the fault is the
  // first period more than the timeout after it.
  const long hb = std::lround(machine().operator_link.heartbeat_period / 1e-3);
  const long timeout = std::lround(machine().operator_link.heartbeat_timeout / 1e-3);
  EXPECT_EQ(std::lround(h.s.safe_at_s / 1e-3), 1000 - hb + timeout + 1);
  exc::RunOptions estop;
  estop.estop_at_s = kOnset;
  const Outcome e = run({{}, 1.1, estop});
  expect_safe(e, {Fault::kEmergencyStop}, 0, 0, "emergency stop at 1 s");
}

}  // namespace
