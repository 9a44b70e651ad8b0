// The controller's real loop shell (run_controller_loop, lockstep) on the real UDP userspace bus
// allocates nothing over 10 000 periods: every operator new on the loop's thread is counted
// (the hub, a plant stand-in and the black-box drain run on other threads and may do as they
// like). With the black box recording, the same, and its log holds every frame.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>
#include <thread>

#include "hal/blackbox_drain.hpp"
#include "firmware/blackbox/blackbox_ring.hpp"
#include "protocol/candump_log.hpp"
#include "firmware/app/controller_loop.hpp"
#include "firmware/node/controller_node.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "machine_params/sensor_scaling.hpp"
#include "protocol/node_filters.hpp"
#include "hal/recording_port.hpp"
#include "sim/scenario/scenario.hpp"
#include "hal/udp_bus_hub.hpp"
#include "hal/udp_bus_port.hpp"

namespace {
thread_local bool t_counting = false;
std::atomic<long> g_allocations{0};
}  // namespace

#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (t_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

void run_counted(bool blackbox) {
  const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", m);
  // The machine on its reference (armed at cycle 0): the supervisor keeps it armed throughout.
  const exc::ExcavatorModel model(m);
  std::vector<exc::Vec3> pose(20000);
  for (std::size_t k = 0; k < pose.size(); ++k) pose[k] = sc.reference_joint_pose(model, static_cast<double>(k) * 1e-3);

  exc::hal::UdpBusHub hub("127.0.0.1:0");
  std::atomic<bool> stop_hub{false};
  std::thread hub_thread([&] {
    while (!stop_hub) hub.poll_once(std::chrono::milliseconds(5));
  });

  exc::hal::PortOptions cpo;
  cpo.rx_ids = exc::protocol::controller_rx_ids(dbc);
  exc::hal::UdpBusPort cport("127.0.0.1", hub.port(), cpo);
  exc::hal::PortOptions ppo;
  ppo.rx_ids = exc::protocol::plant_rx_ids(dbc);
  exc::hal::UdpBusPort pport("127.0.0.1", hub.port(), ppo);

  // The plant stand-in: answers every SYNC with the three encoders and the valve status.
  std::atomic<bool> stop_plant{false};
  std::thread plant([&] {
    exc::protocol::FrameCodec codec(dbc);
    exc::protocol::Frame f;
    exc::protocol::Decoded d;
    // It is the operator's heartbeat too (every 50 SYNCs), its alive counter after the two frames
    // (heartbeat, arm) the test gives the node below.
    exc::protocol::OperatorCmdMsg heartbeat;
    codec.encode(heartbeat, f);
    codec.encode(heartbeat, f);
    while (!stop_plant) {
      if (!pport.wait_readable(std::chrono::milliseconds(5))) continue;
      while (pport.receive(f)) {
        if (codec.decode(f, d) != exc::protocol::Reject::kNone || d.kind != exc::protocol::MessageKind::kSync) continue;
        // The heartbeat before the answers: in lockstep the loop reads it in this same period,
        // so the last SYNC's heartbeat is recorded too (sent after them, it could miss the end).
        exc::protocol::Frame out;
        if (d.sync.cycle % 50 == 0 && codec.encode(heartbeat, out)) pport.send(out);
        for (int j = 0; j < 3; ++j) {
          exc::protocol::EncoderMsg e;
          e.position_counts =
              exc::encoder_rad_to_counts(pose[std::min<std::size_t>(d.sync.cycle, pose.size() - 1)][j], m.sensors);
          e.sync_cycle = d.sync.cycle;
          codec.encode(j, e, out);
          pport.send(out);
        }
        exc::protocol::ValveStatusMsg v;
        v.sync_cycle = d.sync.cycle;
        v.last_cmd_cycle = d.sync.cycle - 1;
        for (std::size_t i = 0; i < 3; ++i) {
          v.p_cap_counts[i] = 20000;
          v.p_rod_counts[i] = 12000;
        }
        codec.encode(v, out);
        pport.send(out);
      }
    }
  });

  exc::ControllerNode node(m, dbc, sc.controller, 1e-3);
  exc::protocol::FrameCodec panel(dbc);
  exc::protocol::OperatorCmdMsg arm;  // a heartbeat, then the arm (an edge)
  exc::protocol::Frame f;
  ASSERT_TRUE(panel.encode(arm, f));
  node.on_frame(f);
  arm.request = 1;
  ASSERT_TRUE(panel.encode(arm, f));
  node.on_frame(f);

  std::vector<exc::ControllerTelemetry> telemetry;
  telemetry.reserve(10001);
  exc::LoopConfig lc;
  lc.mode = exc::TimingMode::kLockstep;
  lc.cycles = 10001;
  lc.wait_for_arm = false;  // armed above
  lc.telemetry = &telemetry;
  const std::atomic<bool> stop{false};
  // First period outside the count (the ports' first datagrams), then 10 000 counted.
  std::unique_ptr<exc::ControllerBlackBox> ring;
  std::unique_ptr<exc::BlackBoxDrain<exc::ControllerBlackBox>> drain;
  std::unique_ptr<exc::RecordingPort<exc::ControllerBlackBox>> recorder;
  const std::string log_path = ::testing::TempDir() + "loop_blackbox.log";
  if (blackbox) {
    ring = std::make_unique<exc::ControllerBlackBox>();
    drain = std::make_unique<exc::BlackBoxDrain<exc::ControllerBlackBox>>(*ring, log_path, "udp0",
                                                                          std::chrono::milliseconds(2));
    recorder = std::make_unique<exc::RecordingPort<exc::ControllerBlackBox>>(cport, *ring);
    drain->start();
  }
  exc::hal::CanPort& loop_port = recorder ? static_cast<exc::hal::CanPort&>(*recorder) : cport;
  lc.cycles = 1;
  exc::LoopResult first = exc::run_controller_loop(node, loop_port, lc, stop);
  ASSERT_TRUE(first.error.empty()) << first.error;
  lc.cycles = 10000;
  g_allocations = 0;
  t_counting = true;
  const exc::LoopResult r = exc::run_controller_loop(node, loop_port, lc, stop);
  t_counting = false;
  const long counted = g_allocations.load();
  exc::BlackBoxCounts box;
  if (drain) box = drain->stop();

  stop_plant = true;
  plant.join();
  stop_hub = true;
  hub_thread.join();
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.cycles, 10000u);
  EXPECT_EQ(node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(node.counters().rejected_total, 0u);
  EXPECT_EQ(telemetry.size(), 10001u);
  EXPECT_EQ(counted, 0) << "operator new calls on the loop's thread";
  if (blackbox) {
    // 10 001 periods: SYNC, 4 answers, VALVE_CMD, CTRL_STATUS each, CTRL_TELEMETRY every
    // 10th, CTRL_REJECTS and the operator's heartbeat (from the plant stand-in) every 100th and 50th.
    const std::uint64_t expected = 10001u * 7u + 1001u + 101u + 201u;
    EXPECT_EQ(box.recorded, expected);
    EXPECT_EQ(box.written, expected);
    EXPECT_EQ(box.dropped, 0u);
    EXPECT_EQ(exc::protocol::read_candump_file(log_path).size(), expected);
  }
  // The counter sees allocations on this thread.
  void* (*volatile allocate)(std::size_t) = ::operator new;  // a call, not a new-expression: not elided
  t_counting = true;
  void* probe = allocate(16);
  t_counting = false;
  ::operator delete(probe);
  EXPECT_EQ(g_allocations.load(), counted + 1);
}

TEST(LoopNoAllocation, LockstepLoopOnTheUdpBusAllocatesNothingIn10000Periods) { run_counted(false); }

TEST(LoopNoAllocation, WithTheBlackBoxRecordingTheLoopStillAllocatesNothingAndTheLogIsComplete) {
  run_counted(true);
}

}  // namespace
