// The control cycle allocates nothing once constructed: every operator new is counted while the
// paper's controllers (SMO / ESO + contouring law + force loop) run a thousand periods.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "firmware/contouring/contouring_presets.hpp"
#include "firmware/cycle/control_cycle.hpp"
#include "firmware/node/controller_node.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "machine_params/sensor_scaling.hpp"
#include "hal/memory_bus.hpp"
#include "protocol/node_filters.hpp"
#include "plant_sim/devices/cia406_device.hpp"
#include "protocol/canopen.hpp"
#include "sim/scenario/scenario.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

// GCC cannot see that the replaced new and delete below pair malloc with free.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

TEST(NoAllocation, ThePaperControllersCycleAllocatesNothing) {
  const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  const exc::ExcavatorModel model(p);
  exc::LineContour c;
  c.start = exc::Vec2(2.3, -0.4);
  c.travel = -0.8;
  c.duration = 8.0;
  c.phi = -100.0 * std::numbers::pi / 180.0;
  const std::array<exc::BoundFunction, 3> b{exc::BoundFunction{0.02, 0.003, 2.0}, exc::BoundFunction{0.05, 0.01, 2.0},
                                            exc::BoundFunction{0.1, 0.02, 2.0}};
  // The paper's SMO and ESO, and the adaptive SMO (eq. (O5)).
  struct Variant {
    exc::ContouringPreset preset;
    bool adaptive;
  };
  for (const Variant variant : {Variant{exc::ContouringPreset::kProposed, false}, Variant{exc::ContouringPreset::kEsoc, false},
                                Variant{exc::ContouringPreset::kProposed, true}}) {
    const exc::ContouringPreset preset = variant.preset;
    exc::ContouringController ctl(model, c, exc::table2_contouring_config(preset, b, 1e-6));
    exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
    exc::SlidingModeObserver adaptive(model, exc::adaptive_smo_config(exc::ControllerConfig{}.smo_adaptive), 1e-3);
    exc::ExtendedStateObserver eso(model, exc::table2_eso_config(), 1e-3);
    exc::Observer& obs = preset == exc::ContouringPreset::kEsoc ? static_cast<exc::Observer&>(eso)
                         : variant.adaptive                     ? static_cast<exc::Observer&>(adaptive)
                                                                : smo;
    exc::ControlCycle cycle(model, p, exc::CycleConfig{}, obs, ctl);
    exc::Measurement m;
    m.q = *model.inverse_kinematics(c.at(0.0).r);
    m.p_cap = exc::Vec3::Constant(5e6);
    m.p_rod = exc::Vec3::Constant(3e6);
    cycle.reset(m);
    g_allocations = 0;
    g_counting = true;
    double sink = 0;
    for (int k = 0; k < 1000; ++k) {
      m.t = 1e-3 * k;
      m.cycle = static_cast<std::uint32_t>(k);
      m.q[0] += 1e-6;
      m.p_cap[1] += 100.0;
      sink += cycle.step(m).spool.sum();
    }
    m.q[2] = std::numeric_limits<double>::quiet_NaN();  // the refusal path too
    sink += cycle.step(m).spool.sum();
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << exc::preset_name(preset) << (variant.adaptive ? ", adaptive SMO" : "");
    EXPECT_TRUE(std::isfinite(sink));
  }
  // The counter works: an allocation while counting is seen.
  // A call through a volatile pointer, not a new-expression: clang elides a new/delete pair.
  void* (*volatile allocate)(std::size_t) = ::operator new;
  g_counting = true;
  void* probe = allocate(sizeof(int));
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 1);
  ::operator delete(probe);
}

// The controller node's whole period as the bus sees it (SYNC out; encoder and valve-status
// frames in through the in-memory CAN port, decoded and E2E-checked; observer, controller, force
// loop; valve command and status encoded and sent), 10 000 periods armed, plus bad frames and an
// operator request on the way: not one allocation. The trench pass too: a path contour with its
// moving frame, through both corners (4.4-8.3 s).
TEST(NoAllocation, TheControllerNodeOnTheBusAllocatesNothing) {
  const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  for (const char* file : {"/scenarios/case1_horizontal.toml", "/scenarios/case2_slope45.toml", "/scenarios/trench_pass.toml"}) {
    const exc::Scenario sc = exc::load_scenario(std::string(EXC_SOURCE_DIR) + file, p);
    exc::ControllerNode node(p, dbc, sc.controller, 1e-3);
    // The machine on its reference (armed at the first period): the supervisor keeps it armed.
    const exc::ExcavatorModel model(p);
    std::vector<exc::Vec3> pose(10002);
    for (std::size_t k = 0; k < pose.size(); ++k) pose[k] = sc.reference_joint_pose(model, static_cast<double>(k) * 1e-3);
    exc::hal::MemoryBus bus;
    exc::hal::CanPort& cport = bus.add_port("controller", exc::protocol::controller_rx_ids(dbc));
    exc::hal::CanPort& sport = bus.add_port("sensors", exc::protocol::plant_rx_ids(dbc));
    exc::protocol::FrameCodec sensors(dbc), panel(dbc);
    exc::protocol::Frame f;
    exc::protocol::OperatorCmdMsg arm;  // a heartbeat, then the arm (an edge)
    ASSERT_TRUE(panel.encode(arm, f));
    node.on_frame(f);
    arm.request = 1;
    ASSERT_TRUE(panel.encode(arm, f));
    node.on_frame(f);
    std::uint64_t k = 0;
    auto period = [&] {
      for (const auto& s : node.begin_cycle()) sport.send(s);
      while (sport.receive(f)) {
      }
      for (int j = 0; j < 3; ++j) {
        exc::protocol::EncoderMsg e;
        e.position_counts = exc::encoder_rad_to_counts(pose[std::min<std::size_t>(k, pose.size() - 1)][j], p.sensors);
        e.sync_cycle = node.cycle();
        sensors.encode(j, e, f);
        sport.send(f);
      }
      exc::protocol::ValveStatusMsg v;
      v.sync_cycle = node.cycle();
      v.last_cmd_cycle = node.cycle() - 1;
      for (std::size_t i = 0; i < 3; ++i) {
        v.p_cap_counts[i] = static_cast<std::uint16_t>(20000 + k % 7);
        v.p_rod_counts[i] = 12000;
      }
      sensors.encode(v, f);
      sport.send(f);
      if (k % 1000 == 500) {  // a corrupted frame now and then
        f.data[5] ^= 0x40;
        sport.send(f);
      }
      if (k % 50 == 0) {  // the operator's heartbeat
        exc::protocol::OperatorCmdMsg hb;
        panel.encode(hb, f);
        sport.send(f);
      }
      while (cport.receive(f)) node.on_frame(f);
      const auto& out = node.end_cycle();
      for (std::size_t i = 0; i < out.count; ++i) cport.send(out.frames[i]);
      ++k;
    };
    period();  // armed here
    ASSERT_EQ(node.mode(), exc::NodeMode::kArmed) << file << ": first fault " << int(node.supervisor().first_fault());
    g_allocations = 0;
    g_counting = true;
    for (int n = 0; n < 10000; ++n) period();
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << file;
    EXPECT_EQ(node.mode(), exc::NodeMode::kArmed) << file;
    EXPECT_EQ(node.counters().rejected_total, 10u) << file;
    EXPECT_EQ(node.counters().incomplete_cycles, 0u) << file;
  }
}

// CiA 406 encoders on every joint (docs/devices.md), with the safety option's SRDO: from the first
// period on, through the encoders' bring-up (NMT, eleven SDO downloads and two uploads each), the
// arm kept until they are operational and 3000 armed periods of Case 1 with an SRDO pair from each
// every 10 ms, the node allocates nothing (nor do the plant's encoders beside it).
TEST(NoAllocation, TheControllerNodeWithCanopenEncodersAllocatesNothing) {
  exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  p.devices.encoder.fill(exc::EncoderProfile::kCanopenCia406Srdo);
  exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::protocol::canopen::move_native_sync_for_canopen(dbc);
  const exc::protocol::Dbc encoders = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/devices/cia406_encoders.dbc");
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", p);
  exc::ControllerNode node(p, dbc, sc.controller, 1e-3, &encoders);
  const exc::ExcavatorModel model(p);
  std::vector<exc::Vec3> pose(3200);
  for (std::size_t k = 0; k < pose.size(); ++k) pose[k] = sc.reference_joint_pose(model, static_cast<double>(k) * 1e-3);
  std::vector<exc::plant::Cia406Device> dev;
  dev.reserve(3);
  for (std::uint8_t id : {std::uint8_t{0x21}, std::uint8_t{0x22}, std::uint8_t{0x23}}) dev.emplace_back(exc::plant::Cia406Device::Config{id, 50000, {}, true, 10});
  for (auto& d : dev) d.power_on(0);
  exc::protocol::FrameCodec sensors(dbc), panel(dbc);
  exc::protocol::Frame f;
  exc::protocol::OperatorCmdMsg arm;  // a heartbeat, then the arm (an edge), kept until ready
  ASSERT_TRUE(panel.encode(arm, f));
  node.on_frame(f);
  arm.request = 1;
  ASSERT_TRUE(panel.encode(arm, f));
  node.on_frame(f);
  std::array<exc::protocol::Frame, exc::ControllerNode::kMaxOut> pending{};
  std::size_t n_pending = 0, armed_periods = 0;
  g_allocations = 0;
  g_counting = true;
  for (std::uint32_t k = 0; k < 3100; ++k) {
    const auto t = static_cast<std::int64_t>(k) * 1000;
    const exc::Vec3& q = pose[k];
    for (auto& d : dev) {
      d.tick(t);
      for (std::size_t i = 0; i < n_pending; ++i) d.on_frame(pending[i], t);
    }
    for (auto& d : dev)
      while (d.next_frame(f)) node.on_frame(f);
    const auto syncs = node.begin_cycle();
    for (std::size_t j = 0; j < 3; ++j) dev[j].set_position_counts(exc::encoder_rad_to_counts(q[static_cast<Eigen::Index>(j)], p.sensors));
    for (const auto& s : syncs)
      for (auto& d : dev) d.on_frame(s, t);
    for (auto& d : dev)
      while (d.next_frame(f)) node.on_frame(f);
    exc::protocol::ValveStatusMsg v;
    v.sync_cycle = node.cycle();
    v.last_cmd_cycle = node.cycle() - 1;
    for (std::size_t i = 0; i < 3; ++i) {
      v.p_cap_counts[i] = 20000;
      v.p_rod_counts[i] = 12000;
    }
    sensors.encode(v, f);
    node.on_frame(f);
    if (k % 50 == 0) {
      exc::protocol::OperatorCmdMsg hb;
      panel.encode(hb, f);
      node.on_frame(f);
    }
    const auto& out = node.end_cycle();
    n_pending = 0;
    for (std::size_t i = 0; i < out.count; ++i)
      if (out.frames[i].id == exc::protocol::canopen::kNmtId || (out.frames[i].id & 0x780u) == 0x600u)
        pending[n_pending++] = out.frames[i];
    armed_periods += node.mode() == exc::NodeMode::kArmed;
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_EQ(node.mode(), exc::NodeMode::kArmed) << "first fault " << int(node.supervisor().first_fault());
  EXPECT_EQ(armed_periods, 3100u - 72u);
  EXPECT_EQ(node.counters().rejected_total, 0u);
  EXPECT_GE(node.counters().srdo_pairs, 3u * 300u);  // pairs from 81-82 ms to 3.1 s: the SRDO path ran
}

}  // namespace

