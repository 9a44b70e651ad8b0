// Lost sensor answers (the plant's whole answer to a SYNC, seeded and reproducible) on the
// in-process bus: the controller predicts the missing joints and keeps every bound at 1 % loss
// in both cases, and at 3 % in Case 1 with the supervisor's input timeout out of the way.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/lockstep/lockstep_runner.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"

namespace {

exc::RunSummary run(const char* file, double loss, int input_timeout_periods = 0) {
  exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  if (input_timeout_periods > 0) m.supervisor.input_timeout_periods = input_timeout_periods;
  const exc::Scenario sc = exc::load_scenario(std::string(EXC_SOURCE_DIR) + file, m, "proposed");
  exc::RunOptions o;
  o.answer_loss = loss;
  return exc::run_lockstep(m, sc, o);
}

void expect_inside(const exc::RunSummary& s, const char* what) {
  EXPECT_FALSE(s.safe) << what << ": the supervisor stopped the run at " << s.safe_at_s << " s, first fault "
                       << static_cast<int>(s.first_fault) - 1;
  EXPECT_EQ(s.unarmed_cycles, 0u) << what;
  EXPECT_EQ(s.bound_violations[0], 0u) << what << ": max |eps_n| " << s.max_abs_eps[0] * 1e3 << " mm";
  EXPECT_EQ(s.bound_violations[1], 0u) << what;
  EXPECT_EQ(s.bound_violations[2], 0u) << what;
  std::printf("%s: max |eps_n| %.3f mm, |eps_t| %.3f mm, |eps_phi| %.4f rad\n", what, s.max_abs_eps[0] * 1e3,
              s.max_abs_eps[1] * 1e3, s.max_abs_eps[2]);
}

TEST(AnswerLoss, OnePercentKeepsEveryBoundInBothCases) {
  expect_inside(run("/scenarios/case1_horizontal.toml", 0.01), "case 1, 1 % lost");
  expect_inside(run("/scenarios/case2_slope45.toml", 0.01), "case 2, 1 % lost");
}

// The law's bridging of lost answers, not the supervisor, is under test here. With the machine's
// 3-period input timeout, 3 % whole-answer loss loses three in a row about once in 37 s
// (0.03^3 per period), and the supervisor stops the run, as it must (this seed: at 6.0 s, on
// enc_boom_timeout); so the timeout is set beyond any run of losses, and the stop is checked.
TEST(AnswerLoss, ThreePercentKeepsEveryBoundInCase1) {
  expect_inside(run("/scenarios/case1_horizontal.toml", 0.03, 1000), "case 1, 3 % lost, no input timeout");
  const exc::RunSummary s = run("/scenarios/case1_horizontal.toml", 0.03);
  ASSERT_TRUE(s.safe);
  EXPECT_EQ(s.first_fault, static_cast<std::uint8_t>(exc::Fault::kEncBoomTimeout) + 1);
}

// The loss is real: the controller flagged the periods it had to predict. Each lost answer costs
// its period only (the E2E check tolerates two lost frames in a row: the next answer's counters,
// up to three values further on, are accepted), so 5 % of 2000 periods: 100, binomial sigma 9.7; 5 sigma each side.
TEST(AnswerLoss, LostAnswersAreSeen) {
  const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", m, "proposed");
  sc.duration = 2.0;
  exc::RunOptions o;
  o.answer_loss = 0.05;
  std::uint64_t predicted = 0;
  o.on_sample = [&](const exc::Sample& s) { predicted += (s.out.flags & exc::kFlagPredictedInput) ? 1 : 0; };
  exc::run_lockstep(m, sc, o);
  EXPECT_GT(predicted, 51u);
  EXPECT_LT(predicted, 149u);
}

}  // namespace

namespace {

// [timing] in the closed loop: the real-time bench's measured actuation delays and 1 % of the
// commands missed (scenario [timing], docs/robustness.md). Every bound is kept in both cases, the
// plant node drops the stated share, and the valves act no sooner than the preset allows.
TEST(ActuationTiming, TheBenchsDelaysAndOnePercentMissedCommandsKeepEveryBoundInBothCases) {
  for (const char* file : {"/scenarios/case1_horizontal.toml", "/scenarios/case2_slope45.toml"}) {
    const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
    exc::Scenario sc = exc::load_scenario(std::string(EXC_SOURCE_DIR) + file, m, "proposed");
    sc.timing.delay_weights = exc::plant::kBenchActuationDelayCounts;
    sc.timing.missed_command_probability = 0.01;
    exc::RunOptions o;
    exc::DriverOutcome driver;
    o.on_driver = [&](const exc::DriverOutcome& d) { driver = d; };
    const exc::RunSummary s = exc::run_lockstep(m, sc, o);
    expect_inside(s, file);
    const double sent = static_cast<double>(driver.missed_commands + driver.acted);
    std::printf("  missed %llu of %.0f commands; SYNC to actuation mean %.0f us, max %.0f us; watchdog trips %llu\n",
                static_cast<unsigned long long>(driver.missed_commands), sent, driver.sync_to_actuation_mean_s * 1e6,
                driver.sync_to_actuation_max_s * 1e6, static_cast<unsigned long long>(driver.trips));
    EXPECT_NEAR(static_cast<double>(driver.missed_commands), 0.01 * sent, 4 * std::sqrt(sent * 0.01 * 0.99)) << file;
    EXPECT_GT(driver.sync_to_actuation_mean_s, 1e-4) << "the preset's mass lies at 0.1-0.3 ms";
    EXPECT_EQ(driver.trips, 0u) << file;
  }
}

}  // namespace
