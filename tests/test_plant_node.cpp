// The plant's bus nodes: valve commands applied, every SYNC answered, the valve driver's
// watchdog putting the spools to neutral when commands stop, bad commands never applied.
#include <gtest/gtest.h>

#include "dbc.hpp"
#include "frame_codec.hpp"
#include "machine_params_toml.hpp"
#include "plant.hpp"
#include "plant_node.hpp"

namespace {

using exc::protocol::Frame;

struct Rig {
  exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::plant::Plant plant{machine, exc::plant::PlantConfig{}};
  exc::plant::PlantNode node{plant, dbc, exc::plant::PlantNodeConfig{0.02}};
  exc::protocol::FrameCodec controller{dbc};
  exc::protocol::FrameCodec reader{dbc};
  Rig() {
    plant.set_joint_state({0.4, -1.2, -0.8}, {0, 0, 0});
    plant.balance_pressures_for_rest();
  }
  Frame command(double s0, bool enable = true) {
    exc::protocol::ValveCmdMsg c;
    c.enable = enable;
    c.spool = {s0, 0.0, 0.0};
    Frame f;
    EXPECT_TRUE(controller.encode(c, f));
    return f;
  }
  void run(double seconds) {
    for (int i = 0; i < static_cast<int>(seconds / 1e-4 + 0.5); ++i) node.step({});
  }
  std::uint8_t status_faults() {
    const auto& out = node.answer();
    exc::protocol::Decoded d;
    for (std::size_t i = 0; i < out.count; ++i)
      if (reader.decode(out.frames[i], d) == exc::protocol::Reject::kNone &&
          d.kind == exc::protocol::MessageKind::kValveStatus)
        return d.valve_status.faults;
    ADD_FAILURE() << "no valve status in the answer";
    return 0xFF;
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

TEST(PlantNode, WatchdogPutsTheSpoolsToNeutralWhenCommandsStop) {
  Rig r;
  EXPECT_EQ(r.status_faults() & 1u, 1u);  // no command yet: tripped, neutral
  for (int k = 0; k < 10; ++k) {
    r.node.on_frame(r.command(0.5));
    r.run(1e-3);
  }
  EXPECT_FALSE(r.node.watchdog_tripped());
  EXPECT_EQ(r.status_faults() & 1u, 0u);
  EXPECT_GT(r.plant.channel(0).state().spool, 0.4);  // 3 ms spool lag, 10 ms of command
  r.run(0.019);  // commands stopped: still inside the 20 ms timeout
  EXPECT_FALSE(r.node.watchdog_tripped());
  r.run(0.002);
  EXPECT_TRUE(r.node.watchdog_tripped());
  EXPECT_EQ(r.node.counters().watchdog_trips, 1u);
  r.run(0.03);  // ten spool time constants
  EXPECT_LT(std::abs(r.plant.channel(0).state().spool), 0.01);
  EXPECT_EQ(r.status_faults() & 1u, 1u);
}

// Synchronous actuation: a command takes effect the offset after its SYNC's sampling instant.
TEST(PlantNode, ActuationOffsetDelaysTheCommandFromTheSync) {
  Rig r;
  exc::plant::PlantNode node(r.plant, r.dbc, exc::plant::PlantNodeConfig{0.02, 5e-4});
  // As in lockstep: the SYNC is decoded, the plant steps up to its instant, then samples.
  exc::protocol::SyncMsg sync;
  exc::protocol::Frame f;
  ASSERT_TRUE(r.controller.encode(sync, f));
  ASSERT_TRUE(node.on_frame(f).has_value());
  for (int i = 0; i < 10; ++i) node.step({});
  node.answer();  // the SYNC's instant
  node.on_frame(r.command(0.5));
  for (int i = 0; i < 5; ++i) node.step({});
  EXPECT_EQ(r.plant.channel(0).state().spool, 0.0);  // not yet: 0.5 ms after the sample
  node.step({});
  node.step({});
  EXPECT_GT(r.plant.channel(0).state().spool, 0.0);
  EXPECT_NEAR(node.counters().sync_to_actuation_max, 5e-4, 1e-4 + 1e-9);
  EXPECT_EQ(node.counters().late_commands, 0u);
}

TEST(PlantNode, DisabledOrCorruptCommandsNeverMoveTheSpools) {
  Rig r;
  Frame bad = r.command(0.8);
  bad.data[3] ^= 0x02;
  r.node.on_frame(bad);
  EXPECT_EQ(r.node.counters().rejected[static_cast<std::size_t>(exc::protocol::Reject::kBadCrc)], 1u);
  r.node.on_frame(r.command(0.8, /*enable=*/false));
  r.run(0.01);
  EXPECT_LT(std::abs(r.plant.channel(0).state().spool), 1e-9);
  EXPECT_EQ(r.node.counters().commands, 1u);  // the disabled one was valid: it holds neutral
}

}  // namespace
