// The plant's bus nodes: valve commands acted on only when fresh, every SYNC answered, the valve
// driver latching neutral when commands stop (3 periods) until the controller's reset, bad
// commands never applied.
#include <gtest/gtest.h>

#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "plant_sim/plant.hpp"
#include "plant_sim/plant_node.hpp"
#include "plant_sim/sync_window.hpp"

namespace {

using exc::protocol::Frame;
namespace vf = exc::protocol::valve_fault;

exc::plant::PlantNodeConfig node_config(double command_timeout, double actuation_offset = 0.0) {
  exc::plant::PlantNodeConfig c;
  c.command_timeout = command_timeout;
  c.actuation_offset = actuation_offset;
  return c;
}

struct Rig {
  exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::plant::Plant plant{machine, exc::plant::PlantConfig{}};
  exc::plant::PlantNode node{plant, dbc, node_config(3e-3)};
  exc::protocol::FrameCodec controller{dbc};
  exc::protocol::FrameCodec reader{dbc};
  std::uint32_t cycle = 0;
  Rig() {
    plant.set_joint_state({0.4, -1.2, -0.8}, {0, 0, 0});
    plant.balance_pressures_for_rest();
  }
  void sync(exc::plant::PlantNode& n) {
    exc::protocol::SyncMsg s;
    s.cycle = cycle;
    Frame f;
    EXPECT_TRUE(controller.encode(s, f));
    EXPECT_TRUE(n.on_frame(f).has_value());
  }
  void sync() { sync(node); }
  // The controller's command answering the current SYNC (or `for_cycle`).
  Frame command(double s0, bool enable = true, bool reset = false, std::int64_t for_cycle = -1) {
    exc::protocol::ValveCmdMsg c;
    c.enable = enable;
    c.driver_reset = reset;
    c.sync_cycle = for_cycle >= 0 ? static_cast<std::uint32_t>(for_cycle) : cycle;
    c.spool = {s0, 0.0, 0.0};
    Frame f;
    EXPECT_TRUE(controller.encode(c, f));
    return f;
  }
  void run(double seconds) {
    for (int i = 0; i < static_cast<int>(seconds / 1e-4 + 0.5); ++i) node.step({});
  }
  // One period of node n: SYNC, the answer, this command, 1 ms of plant time.
  void period(exc::plant::PlantNode& n, const Frame& cmd) {
    sync(n);
    n.answer();
    n.on_frame(cmd);
    for (int i = 0; i < 10; ++i) n.step({});
    ++cycle;
  }
  // One period: SYNC, its command, 1 ms of plant time.
  void period(double s0, bool reset = false) {
    sync();
    node.on_frame(command(s0, true, reset));
    run(1e-3);
    ++cycle;
  }
  exc::protocol::ValveStatusMsg status() {
    const auto& out = node.answer();
    exc::protocol::Decoded d;
    for (std::size_t i = 0; i < out.count; ++i)
      if (reader.decode(out.frames[i], d) == exc::protocol::Reject::kNone &&
          d.kind == exc::protocol::MessageKind::kValveStatus)
        return d.valve_status;
    ADD_FAILURE() << "no valve status in the answer";
    return {};
  }
};

TEST(PlantNode, AnswersSyncWithThreeEncodersAndTheValveStatus) {
  Rig r;
  exc::protocol::SyncMsg s;
  s.cycle = 42;
  Frame f;
  ASSERT_TRUE(r.controller.encode(s, f));
  const auto cycle = r.node.on_frame(f);
  ASSERT_TRUE(cycle.has_value());
  EXPECT_EQ(*cycle, 42u);
  const auto& out = r.node.answer();
  ASSERT_EQ(out.count, 4u);
  int encoders = 0;
  for (std::size_t i = 0; i < out.count; ++i) {
    exc::protocol::Decoded d;
    ASSERT_EQ(r.reader.decode(out.frames[i], d), exc::protocol::Reject::kNone);
    if (d.joint() >= 0) {
      ++encoders;
      EXPECT_NEAR(d.enc.position_rad, r.plant.q()[static_cast<std::size_t>(d.joint())], 1e-3);
    }
  }
  EXPECT_EQ(encoders, 3);
}

TEST(PlantNode, TheDriverLatchesNeutralWhenCommandsStopAndOnlyAResetClearsIt) {
  Rig r;
  EXPECT_TRUE(r.status().faults & vf::kLatched);  // power-up: latched, neutral
  r.period(0.5);                                  // a fresh command, but no reset: not acted on
  EXPECT_EQ(r.plant.channel(0).state().spool, 0.0);
  r.period(0.5, /*reset=*/true);
  for (int k = 0; k < 9; ++k) r.period(0.5);
  EXPECT_FALSE(r.node.watchdog_tripped());
  const auto st = r.status();
  EXPECT_EQ(st.faults, 0u);
  EXPECT_EQ(st.last_cmd_cycle, r.cycle - 1);  // it reports the command it acted on last
  EXPECT_GT(r.plant.channel(0).state().spool, 0.4);  // 3 ms spool lag, 10 ms of command
  // Commands stop: the last was acted on 1 ms ago; the timeout is 3 ms after it, checked at
  // each 0.1 ms plant step (so the first step past it, 3.1 ms after the command, trips).
  r.run(2.0e-3);
  EXPECT_FALSE(r.node.watchdog_tripped());
  r.run(0.2e-3);
  EXPECT_TRUE(r.node.watchdog_tripped());
  EXPECT_EQ(r.node.counters().watchdog_trips, 1u);
  EXPECT_EQ(r.status().faults, vf::kLatched | vf::kTimeout);
  r.run(0.03);  // ten spool time constants
  EXPECT_LT(std::abs(r.plant.channel(0).state().spool), 0.01);
  // Fresh commands again: the latch holds, the spools stay neutral, every status says so.
  for (int k = 0; k < 20; ++k) {
    r.period(0.8);
    EXPECT_TRUE(r.status().faults & vf::kLatched);
  }
  EXPECT_LT(std::abs(r.plant.channel(0).state().spool), 0.01);
  r.period(0.8, /*reset=*/true);
  EXPECT_FALSE(r.node.watchdog_tripped());
  EXPECT_EQ(r.node.counters().driver_resets, 2u);
  EXPECT_GT(r.plant.channel(0).state().spool, 0.1);
}

TEST(PlantNode, OnlyCommandsForTheLatestSyncOrTheOneBeforeAreActedOn) {
  Rig r;
  r.period(0.0, true);
  for (int k = 0; k < 20; ++k) r.period(0.0);
  r.sync();  // SYNC 21: its command is not sent; older ones are
  for (std::int64_t age = 2; age <= 14; ++age) r.node.on_frame(r.command(0.9, true, false, r.cycle - age));
  EXPECT_EQ(r.node.counters().command_counts[0], 13u);  // stale
  r.run(1e-3);
  EXPECT_EQ(r.plant.channel(0).state().spool, 0.0);
  ++r.cycle;
  r.sync();  // SYNC 22, then the command for 21: late by one period, acted on
  r.node.on_frame(r.command(0.3, true, false, r.cycle - 1));
  r.run(0.5e-3);
  EXPECT_GT(r.plant.channel(0).state().spool, 0.0);
}

// Synchronous actuation: a command takes effect the offset after its SYNC's sampling instant.
TEST(PlantNode, ActuationOffsetDelaysTheCommandFromTheSync) {
  Rig r;
  exc::plant::PlantNode node(r.plant, r.dbc, node_config(3e-3, 5e-4));
  // As in lockstep: the SYNC is decoded, the plant steps up to its instant, then samples.
  r.sync(node);
  node.on_frame(r.command(0.0, true, /*reset=*/true));
  for (int i = 0; i < 10; ++i) node.step({});
  ++r.cycle;
  r.sync(node);
  node.answer();  // the SYNC's instant
  node.on_frame(r.command(0.5));
  for (int i = 0; i < 5; ++i) node.step({});
  EXPECT_EQ(r.plant.channel(0).state().spool, 0.0);  // not yet: 0.5 ms after the sample
  node.step({});
  node.step({});
  EXPECT_GT(r.plant.channel(0).state().spool, 0.0);
  EXPECT_NEAR(node.counters().sync_to_actuation_max, 5e-4, 1e-4 + 1e-9);  // the reset's too: 0.5 ms after its SYNC
  EXPECT_EQ(node.counters().late_commands, 0u);
}

TEST(PlantNode, DisabledOrCorruptCommandsNeverMoveTheSpools) {
  Rig r;
  r.sync();
  Frame bad = r.command(0.8, true, true);
  bad.data[3] ^= 0x02;
  r.node.on_frame(bad);
  EXPECT_EQ(r.node.counters().rejected[static_cast<std::size_t>(exc::protocol::Reject::kBadCrc)], 1u);
  r.node.on_frame(r.command(0.8, /*enable=*/false, /*reset=*/true));
  r.run(0.002);
  EXPECT_LT(std::abs(r.plant.channel(0).state().spool), 1e-9);
  EXPECT_EQ(r.node.counters().commands, 1u);  // the disabled one was valid: it holds neutral
}

}  // namespace

namespace {

// The sampler draws each bin as often as its weight says (within 4 sigma of the binomial count)
// and uniformly within it; a missed command as often as its probability.
TEST(ActuationTiming, DelaysFollowTheHistogramAndMissesTheirProbability) {
  exc::plant::ActuationTiming t;
  t.delay_weights[2] = 1.0;
  t.delay_weights[3] = 3.0;
  t.delay_weights[7] = 4.0;
  t.missed_command_probability = 0.05;
  exc::plant::ActuationTimingSampler s(t);
  const int n = 200000;
  std::array<int, exc::plant::kDelayBins> count{};
  std::array<double, exc::plant::kDelayBins> within{};  // mean position inside the bin, 0..1
  int missed = 0;
  for (int i = 0; i < n; ++i) {
    const double d = s.delay();
    const auto bin = static_cast<std::size_t>(d / exc::plant::kDelayBin);
    ASSERT_LT(bin, exc::plant::kDelayBins);
    ++count[bin];
    within[bin] += d / exc::plant::kDelayBin - static_cast<double>(bin);
    missed += s.missed();
  }
  for (std::size_t b = 0; b < exc::plant::kDelayBins; ++b) {
    const double p = t.delay_weights[b] / 8.0, expected = n * p, sigma = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(count[b], expected, 4 * sigma + 1e-9) << "bin " << b;
    if (count[b] > 0) {
      EXPECT_NEAR(within[b] / count[b], 0.5, 0.01) << "uniform within bin " << b;
    }
  }
  const double sigma = std::sqrt(n * 0.05 * 0.95);
  EXPECT_NEAR(missed, n * 0.05, 4 * sigma);
  exc::plant::ActuationTimingSampler none(exc::plant::ActuationTiming{});
  EXPECT_EQ(none.delay(), 0.0);
  EXPECT_FALSE(none.missed());
}

// In the node: every command acts at its drawn delay after its SYNC, never before the command
// ahead of it, and a missed command never reaches the valve driver.
TEST(PlantNode, ARandomDelayActsEachCommandLateButInOrderAndMissedOnesNeverArrive) {
  Rig r;
  exc::plant::PlantNodeConfig cfg = node_config(3e-3);
  cfg.timing.delay_weights[1] = 1.0;   // 0.1-0.2 ms
  cfg.timing.delay_weights[14] = 1.0;  // 1.4-1.5 ms: after the next SYNC
  cfg.timing.missed_command_probability = 0.05;
  cfg.timing.seed = 7;
  exc::plant::PlantNode node(r.plant, r.dbc, cfg);
  int sent = 0;
  for (int k = 0; k < 2000; ++k) {
    r.period(node, r.command(k % 2 ? 0.3 : -0.3, true, k == 0));
    ++sent;
  }
  const auto& c = node.counters();
  std::uint64_t refused = 0;
  for (std::size_t i = 0; i < c.command_counts.size(); ++i)
    if (i != static_cast<std::size_t>(exc::protocol::CommandCount::kTrips)) refused += c.command_counts[i];
  std::printf("sent %d, missed %llu, acted %llu, refused %llu, SYNC to actuation mean %.0f us, max %.0f us\n", sent,
              static_cast<unsigned long long>(c.missed_commands), static_cast<unsigned long long>(c.commands),
              static_cast<unsigned long long>(refused),
              c.sync_to_actuation_sum / static_cast<double>(c.sync_to_actuation_n) * 1e6, c.sync_to_actuation_max * 1e6);
  ASSERT_EQ(c.watchdog_trips, 0u) << "this seed never misses three in a row";
  EXPECT_NEAR(static_cast<double>(c.missed_commands), 0.05 * sent, 4 * std::sqrt(sent * 0.05 * 0.95));
  EXPECT_EQ(c.missed_commands + c.commands + refused, static_cast<std::uint64_t>(sent))
      << "every command is missed (never seen by the driver), acted on, or refused by the driver";
  EXPECT_LE(c.commands - c.sync_to_actuation_n, 1u) << "each command acted on is actuated (the last may be pending)";
  // A delay at or below 1.5 ms, or more where the command ahead of it was later still.
  EXPECT_GE(c.sync_to_actuation_max, 1.4e-3 - 1e-9);
  std::uint64_t early = 0;
  for (std::size_t b = 0; b < 1; ++b) early += c.sync_to_actuation_hist[b];
  EXPECT_EQ(early, 0u) << "no command acts within 0.1 ms of its SYNC";
}

// A valve update every 5th period: the driver checks and takes every command, the valves act on
// the one answering SYNC 1, 6, 11, ... and hold it for five periods; the others are counted held.
TEST(PlantNode, ValvesUpdatedEveryFifthPeriodHoldTheCommandOfSyncOneSixEleven) {
  Rig r;
  exc::plant::PlantNodeConfig cfg = node_config(3e-3);
  cfg.timing.valve_update_every_periods = 5;
  exc::plant::PlantNode node(r.plant, r.dbc, cfg);
  double taken = 0.0;
  for (int k = 0; k < 23; ++k) {
    r.period(node, r.command(0.02 * (k + 1), true, k == 0));
    ASSERT_NEAR(node.driver().spools()[0], 0.02 * (k + 1), 1e-3) << "the driver takes every command, period " << k;
    if (k % 5 == 0) taken = node.driver().spools()[0];
    EXPECT_EQ(r.plant.valve_commands()[0], taken) << "period " << k;
  }
  const auto& c = node.counters();
  EXPECT_EQ(c.commands, 23u);
  EXPECT_EQ(c.held_commands, 23u - 5u) << "periods 0, 5, 10, 15, 20 act";
  EXPECT_EQ(c.sync_to_actuation_n, 5u);
  EXPECT_EQ(c.watchdog_trips, 0u) << "the driver's own timeout sees every command";
}

// The real-time plant's SYNC window: answered up to exactly its length after the SYNC arrived,
// refused one nanosecond later, each refusal counted; an unknown receive time counts as now. The
// plant's window stays inside the 128 periods after which a 7-bit SyncCycle repeats.
TEST(SyncWindow, AnswersASyncOnlyWithinItsWindowAfterItsArrival) {
  static_assert(exc::plant::kSyncWindowPeriods > 0 && exc::plant::kSyncWindowPeriods < 128 / 2);
  constexpr std::int64_t kPeriodNs = 1'000'000;
  exc::plant::SyncWindow w(exc::plant::kSyncWindowPeriods * kPeriodNs);
  const std::int64_t rx = 5'000'000'000, end = rx + exc::plant::kSyncWindowPeriods * kPeriodNs;
  EXPECT_TRUE(w.admits(rx, rx));
  EXPECT_TRUE(w.admits(rx, end));
  EXPECT_FALSE(w.admits(rx, end + 1));
  EXPECT_FALSE(w.admits(rx, rx + 128 * kPeriodNs));  // the stale answer whose 7-bit echo would match
  EXPECT_TRUE(w.admits(0, rx + 128 * kPeriodNs));
  EXPECT_EQ(w.outside(), 2u);
}

}  // namespace
