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
  for (auto preset : {exc::ContouringPreset::kProposed, exc::ContouringPreset::kEsoc}) {
    exc::ContouringController ctl(model, c, exc::table2_contouring_config(preset, b, 1e-6));
    exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
    exc::ExtendedStateObserver eso(model, exc::table2_eso_config(), 1e-3);
    exc::Observer& obs = preset == exc::ContouringPreset::kEsoc ? static_cast<exc::Observer&>(eso) : smo;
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
    EXPECT_EQ(g_allocations.load(), 0) << exc::preset_name(preset);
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

}  // namespace

