// The controller as a bus node, black box: frames in, frames out. Sensor frames are made with an
// independent codec instance (the sensors' side), the node's answers decoded the same way.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "tests/support/node_harness.hpp"

namespace {

using exc::protocol::Frame;
using exc::protocol::Reject;

using exc::test::NodeHarness;

TEST(ControllerNode, ReadyUntilArmedThenControlsUntilDisarmed) {
  NodeHarness b;
  for (int k = 0; k < 5; ++k) {
    const auto cmd = b.period();
    EXPECT_FALSE(cmd.enable);
    for (double s : cmd.spool) EXPECT_EQ(s, 0.0);
  }
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kReady);
  b.node.on_frame(b.request(1));
  auto cmd = b.period();
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kArmed);
  EXPECT_TRUE(cmd.enable);
  EXPECT_EQ(b.node.counters().arms, 1u);
  b.node.on_frame(b.request(2));
  cmd = b.period();
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kReady);
  EXPECT_FALSE(cmd.enable);
  for (double s : cmd.spool) EXPECT_EQ(s, 0.0);
}

// CTRL_TELEMETRY goes out in every period whose cycle is a multiple of 10, and only then. It
// says what the node computed: the errors, bounds and estimates of the period's output, the
// spools VALVE_CMD carried, the tip of the measured pose (forward kinematics, computed here
// again from the measurement), to the signals' resolution.
TEST(ControllerNode, TelemetryEveryTenthPeriodIsWhatThePeriodComputed) {
  NodeHarness b;
  for (int k = 0; k < 5; ++k) b.period();
  b.node.on_frame(b.request(1));
  const exc::ExcavatorModel model(b.machine);
  int sent = 0;
  for (int k = 0; k < 60; ++k) {
    const std::uint32_t cycle = b.node.cycle();
    b.node.begin_cycle();
    for (int j = 0; j < 3; ++j) b.node.on_frame(b.encoder(j, b.sc.controller.q_initial[j] + 2e-5 * k * (j + 1)));
    b.node.on_frame(b.valve_status_at_rest(b.sc.controller.q_initial));
    const auto& out = b.node.end_cycle();
    exc::protocol::Decoded d;
    bool has = false;
    exc::protocol::ValveCmdMsg cmd;
    exc::protocol::CtrlTelemetryMsg tm;
    for (std::size_t i = 0; i < out.count; ++i) {
      ASSERT_EQ(b.reader.decode(out.frames[i], d), Reject::kNone);
      if (d.kind == exc::protocol::MessageKind::kValveCmd) cmd = d.valve_cmd;
      if (d.kind == exc::protocol::MessageKind::kCtrlTelemetry) has = true, tm = d.ctrl_telemetry;
    }
    ASSERT_EQ(has, cycle % 10 == 0) << "cycle " << cycle;
    if (!has) continue;
    ++sent;
    const exc::CycleOutput& o = b.node.last_output();
    const exc::Measurement& m = b.node.last_measurement();
    EXPECT_EQ(tm.cycle, cycle);
    EXPECT_EQ(tm.mode, static_cast<std::uint8_t>(exc::NodeMode::kArmed));
    EXPECT_TRUE(tm.controlled);
    EXPECT_TRUE(tm.inputs_complete);
    EXPECT_EQ(tm.flags, o.flags);
    const exc::Vec3 tip = model.forward_kinematics(m.q);
    for (std::size_t i = 0; i < 3; ++i) {
      const auto k3 = static_cast<Eigen::Index>(i);
      EXPECT_NEAR(tm.eps[i], o.control.eps[k3], 0.5e-5 + 1e-12) << i;
      EXPECT_NEAR(tm.bound[i], o.control.bound[k3], 0.5e-5 + 1e-12) << i;
      EXPECT_NEAR(tm.d_hat[i], o.d_hat[k3], 0.01 + 1e-9) << i;
      EXPECT_EQ(tm.spool[i], cmd.spool[i]) << i;  // the same value, the same rounding
    }
    for (std::size_t i = 0; i < 2; ++i) {
      const auto k2 = static_cast<Eigen::Index>(i);
      EXPECT_NEAR(tm.tip[i], tip[k2], 1e-4 + 1e-12) << i;
      EXPECT_NEAR(tm.ref[i], o.control.r_ref[k2], 1e-4 + 1e-12) << i;
    }
    EXPECT_GT(tm.bound[0], 0.0);
  }
  EXPECT_EQ(sent, 6);
}

// A period without every sensor answer still runs: the missing joint moves on at its
// estimated rate, the others take their new values, and the period is counted and flagged.
TEST(ControllerNode, IncompletePeriodPredictsTheMissingJoint) {
  NodeHarness b;
  b.node.on_frame(b.request(1));
  for (int k = 0; k < 5; ++k) b.period();
  const double q1 = b.node.last_measurement().q[1];
  const double rate = b.node.last_output().qd_hat[1];
  const std::uint64_t before = b.node.counters().incomplete_cycles;
  const auto cmd = b.period(/*all_inputs=*/false);  // the arm encoder (joint 1) does not answer
  EXPECT_EQ(b.node.counters().incomplete_cycles, before + 1);
  EXPECT_TRUE(cmd.enable);
  EXPECT_DOUBLE_EQ(b.node.last_measurement().q[1], q1 + rate * 1e-3);
  EXPECT_TRUE(exc::node_telemetry(b.node).flags & exc::kFlagPredictedInput);
  b.period();
  EXPECT_FALSE(exc::node_telemetry(b.node).flags & exc::kFlagPredictedInput);
}

// The SYNC numbers the controller's deadlines: a shell that skipped periods says so.
TEST(ControllerNode, SyncNumbersTheDeadlineTheShellGives) {
  NodeHarness b;
  exc::protocol::Decoded d;
  ASSERT_EQ(b.reader.decode(b.node.begin_cycle(7).front(), d), Reject::kNone);
  EXPECT_EQ(d.sync.cycle, 7u);
  b.node.end_cycle();
  EXPECT_EQ(exc::node_telemetry(b.node).t, 7e-3);
  ASSERT_EQ(b.reader.decode(b.node.begin_cycle().front(), d), Reject::kNone);
  EXPECT_EQ(d.sync.cycle, 8u);
}

TEST(ControllerNode, SyncCarriesTheCycleAndStatusTheMode) {
  NodeHarness b;
  for (std::uint32_t k = 0; k < 3; ++k) {
    exc::protocol::Decoded d;
    ASSERT_EQ(b.reader.decode(b.node.begin_cycle().front(), d), Reject::kNone);
    ASSERT_EQ(d.kind, exc::protocol::MessageKind::kSync);
    EXPECT_EQ(d.sync.cycle, k);
    const auto& out = b.node.end_cycle();
    bool status = false;
    for (std::size_t i = 0; i < out.count; ++i)
      if (b.reader.decode(out.frames[i], d) == Reject::kNone && d.kind == exc::protocol::MessageKind::kCtrlStatus) {
        status = true;
        EXPECT_EQ(d.ctrl_status.mode, 0);  // init: no sensor has answered yet
        EXPECT_EQ(d.ctrl_status.cycle, k);
        EXPECT_EQ(d.ctrl_status.controller_kind, 1);  // proposed (case 1's configured controller)
      }
    EXPECT_TRUE(status);
  }
}

TEST(ControllerNode, ArmRefusedWithoutEverySensorAnswer) {
  NodeHarness b;
  // Before every input has been heard once the node is in init: a request waits for ready.
  b.node.on_frame(b.request(1));
  b.period(/*all_inputs=*/false);
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kInit);
  EXPECT_TRUE(b.node.arm_requested());
  b.node.on_frame(b.request(2));  // withdrawn
  b.period();
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kReady);
  // Ready: a period without every answer refuses the request (the start is judged on a whole
  // measurement).
  b.node.on_frame(b.request(1));
  b.period(/*all_inputs=*/false);
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kReady);
  EXPECT_EQ(b.node.last_refusal(), exc::ArmRefusal::kInputsIncomplete);
  EXPECT_EQ(b.node.counters().incomplete_cycles, 2u);
  EXPECT_FALSE(b.node.arm_requested());
}

TEST(ControllerNode, UnknownContourOrImpossibleControllerRefused) {
  NodeHarness b;
  b.node.on_frame(b.request(1, 0, 7));
  EXPECT_EQ(b.node.last_refusal(), exc::ArmRefusal::kUnknownContour);
  b.node.on_frame(b.request(1, 4));  // joint_pd cannot follow a contour
  EXPECT_EQ(b.node.last_refusal(), exc::ArmRefusal::kUnknownController);
  b.period();
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kReady);
  EXPECT_EQ(b.node.counters().refused_requests, 2u);
  b.node.on_frame(b.request(1, 3));  // ESOC
  b.period();
  EXPECT_EQ(b.node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(b.node.active_controller(), exc::ControllerKind::kEsoc);
}

// Each bad frame is rejected, counted under its reason, and changes nothing the cycle uses.
TEST(ControllerNode, BadFramesRejectedByReasonNeverActedOn) {
  NodeHarness b;
  b.period();
  const exc::Vec3 q0 = b.node.last_measurement().q;
  const double moved = q0[0] + 0.2;

  auto offer = [&](Frame f, Reject why) {
    const auto before = b.node.counters().rejected[static_cast<std::size_t>(why)];
    b.node.begin_cycle();
    b.node.on_frame(f);
    EXPECT_FALSE(b.node.inputs_complete()) << exc::protocol::reject_name(why);
    EXPECT_EQ(b.node.counters().rejected[static_cast<std::size_t>(why)], before + 1) << exc::protocol::reject_name(why);
    b.node.end_cycle();
    EXPECT_EQ(b.node.last_measurement().q[0], q0[0]) << exc::protocol::reject_name(why);
  };

  Frame unknown = b.encoder(0, moved);
  unknown.id = 0x555;
  offer(unknown, Reject::kUnknownId);

  Frame classic = b.encoder(0, moved);
  classic.flags = 0;
  offer(classic, Reject::kWrongFormat);

  Frame shortened = b.encoder(0, moved);
  shortened.len = 4;
  offer(shortened, Reject::kWrongLength);

  Frame corrupt = b.encoder(0, moved);
  corrupt.data[3] ^= 0x10;
  offer(corrupt, Reject::kBadCrc);

  // The four frames above used up counter values the controller never accepted: this one skips,
  // is rejected and re-synchronises the receiver to its counter.
  Frame good = b.encoder(0, q0[0]);
  offer(good, Reject::kSkippedCounter);
  Frame repeated = good;
  repeated.data[4] ^= 0x01;  // new content, same counter (byte 2), CRC made valid again
  ASSERT_TRUE(exc::protocol::e2e_reprotect(b.dbc, repeated, good.data[2]));
  offer(repeated, Reject::kRepeatedCounter);

  b.encoder(0, moved);  // three frames the controller never sees (two are tolerated): the next skips
  b.encoder(0, moved);
  b.encoder(0, moved);
  offer(b.encoder(0, moved), Reject::kSkippedCounter);

  EXPECT_EQ(b.node.counters().rejected_total, 7u);
}

// Counter 15 is never sent (profile 01 counts 0..14); with a valid CRC only the range check
// catches it. The operator's frames are P01.
TEST(ControllerNode, AliveCounter15IsOutOfRange) {
  NodeHarness b;
  Frame f = b.heartbeat();
  f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0xF0) | 0x0F);
  f.data[0] = exc::protocol::e2e_p01_crc(b.dbc.find("OPERATOR_CMD")->e2e_data_id, f.data.data(), f.len);
  b.node.begin_cycle();
  b.node.on_frame(f);
  EXPECT_EQ(b.node.counters().rejected[static_cast<std::size_t>(Reject::kOutOfRange)], 1u);
  EXPECT_EQ(b.node.counters().operator_frames, 0u);
}

TEST(ControllerNode, EncoderFaultBitKeepsTheLastValue) {
  NodeHarness b;
  b.period();
  const double q0 = b.node.last_measurement().q[2];
  exc::protocol::EncoderMsg e;
  e.status = 1;
  e.position_counts = b.counts(q0 + 0.3);
  e.sync_cycle = b.node.cycle();  // the coming period's SYNC
  Frame f;
  ASSERT_TRUE(b.sensors.encode(2, e, f));
  b.node.begin_cycle();
  b.node.on_frame(f);
  b.node.end_cycle();
  EXPECT_EQ(b.node.last_measurement().q[2], q0);
  EXPECT_EQ(b.node.counters().encoder_faults, 1u);
  EXPECT_EQ(b.node.counters().late_answers, 0u);
}

// Answers a node held back for 128 periods (a backlog it sent late: the valve status's 7-bit
// echo then names the current period). The encoders' 15-bit echo does not: they are late, their
// values unused, the period predicted. The valve status passes its echo, but the command it
// reports acting on is 129 periods old: the command-age fault, safe at once.
TEST(ControllerNode, AnswersHeldBack128PeriodsAreNotTakenAsCurrent) {
  for (const bool valve : {false, true}) {
    SCOPED_TRACE(valve ? "the valve status held back" : "the encoders held back");
    NodeHarness b;
    b.node.on_frame(b.request(1));
    for (int k = 0; k < 200; ++k) {
      if (k % 50 == 49) b.node.on_frame(b.heartbeat());
      b.period();
    }
    ASSERT_EQ(b.node.mode(), exc::NodeMode::kArmed);
    const std::uint64_t late = b.node.counters().late_answers, incomplete = b.node.counters().incomplete_cycles;
    const double q0 = b.node.last_measurement().q[0];
    b.node.begin_cycle();
    for (int j = 0; j < 3; ++j) {
      exc::protocol::EncoderMsg e;
      e.position_counts = b.counts(b.sc.controller.q_initial[j] + 0.05);  // what the machine was 128 ms ago
      e.sync_cycle = b.node.cycle() - (valve ? 0 : 128);
      Frame f;
      ASSERT_TRUE(b.sensors.encode(j, e, f));
      b.node.on_frame(f);
    }
    b.node.on_frame(valve ? b.valve_status_at_rest(b.sc.controller.q_initial, 0, 1, 128) : b.valve_status());
    b.node.end_cycle();
    if (valve) {
      EXPECT_EQ(b.node.mode(), exc::NodeMode::kSafe);
      EXPECT_EQ(b.node.supervisor().first_fault(), static_cast<std::uint8_t>(exc::Fault::kValveCommandAge) + 1);
    } else {
      EXPECT_EQ(b.node.counters().late_answers, late + 3);
      EXPECT_EQ(b.node.counters().incomplete_cycles, incomplete + 1);
      EXPECT_NEAR(b.node.last_measurement().q[0], q0, 1e-3);  // predicted, not the held-back value
      EXPECT_EQ(b.node.mode(), exc::NodeMode::kArmed);
    }
  }
}

TEST(ControllerNode, MeasurementIsTheDecodedSensorValue) {
  NodeHarness b;
  b.period();
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(b.node.last_measurement().q[j], b.sc.controller.q_initial[j], b.machine.sensors.encoder_resolution());
  EXPECT_NEAR(b.node.last_measurement().p_cap[0], 5e6, b.machine.sensors.pressure_resolution());
  EXPECT_NEAR(b.node.last_measurement().p_rod[2], 3e6, b.machine.sensors.pressure_resolution());
}

// A run armed at any cycle is the run armed at cycle 0, to the last bit, when the sensors answer
// the same: the controller's time counts periods from the arm ((N + k) T - N T is not k T in
// floating point). Between runs the senders are forgotten (a restarted plant's counters start
// again); without that the restarted sensors' first answers are refused and the arm with them.
TEST(ControllerNode, ALaterRunSeesTheSameTimesAsTheFirst) {
  NodeHarness first, later;
  auto run = [](NodeHarness& h, exc::protocol::FrameCodec& sensors, int periods) {
    std::vector<exc::ControllerTelemetry> out;
    for (int k = 0; k < periods; ++k) {
      h.node.begin_cycle();
      for (int j = 0; j < 3; ++j) {  // the joints move a little, the same in both runs
        exc::protocol::EncoderMsg e;
        e.position_counts = h.counts(h.sc.controller.q_initial[j] + 2e-3 * std::sin(0.01 * k + j));
        e.sync_cycle = h.node.cycle();
        exc::protocol::Frame f;
        EXPECT_TRUE(sensors.encode(j, e, f));
        h.node.on_frame(f);
      }
      exc::protocol::ValveStatusMsg v;
      v.sync_cycle = h.node.cycle();
      v.last_cmd_cycle = h.node.cycle() - 1;
      for (std::size_t i = 0; i < 3; ++i) {
        v.p_cap_counts[i] = static_cast<std::uint16_t>(exc::pressure_pa_to_counts(5e6 + 1e4 * k, h.machine.sensors));
        v.p_rod_counts[i] = static_cast<std::uint16_t>(exc::pressure_pa_to_counts(3e6, h.machine.sensors));
      }
      exc::protocol::Frame f;
      EXPECT_TRUE(sensors.encode(v, f));
      h.node.on_frame(f);
      if (k % 50 == 49) h.node.on_frame(h.heartbeat());  // the operator is heard
      h.node.end_cycle();
      out.push_back(exc::node_telemetry(h.node));
    }
    return out;
  };
  first.node.on_frame(first.request(1));
  const auto a = run(first, first.sensors, 600);

  later.node.on_frame(later.request(1));  // a first run of its own, then a disarm
  run(later, later.sensors, 4321);
  later.node.on_frame(later.request(2));
  later.node.forget_senders();
  exc::protocol::FrameCodec restarted(later.dbc);  // the plant started again: its counters from 0
  later.node.on_frame(later.request(1));
  const std::uint32_t arm_cycle = later.node.cycle();
  const auto b = run(later, restarted, 600);
  ASSERT_EQ(later.node.counters().arms, 2u);
  EXPECT_EQ(later.node.counters().rejected_total, 0u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE("period " + std::to_string(k) + " of the run");
    ASSERT_EQ(b[k].cycle, arm_cycle + k);
    ASSERT_EQ(a[k].mode, static_cast<std::uint8_t>(exc::NodeMode::kArmed));
    ASSERT_EQ(b[k].mode, a[k].mode);
    // Bit for bit: the reference, the errors, the observer, the command.
    ASSERT_EQ(a[k].r_ref, b[k].r_ref);
    ASSERT_EQ(a[k].eps, b[k].eps);
    ASSERT_EQ(a[k].bound, b[k].bound);
    ASSERT_EQ(a[k].d_hat, b[k].d_hat);
    ASSERT_EQ(a[k].force_desired, b[k].force_desired);
    ASSERT_EQ(a[k].spool, b[k].spool);
  }
}

TEST(ControllerNode, DbcScalingMustAgreeWithTheMachineFile) {
  NodeHarness b;
  exc::MachineParams other = b.machine;
  other.sensors.encoder_bits = 16;
  EXPECT_THROW(exc::ControllerNode(other, b.dbc, b.sc.controller, 1e-3), std::invalid_argument);
}

}  // namespace
