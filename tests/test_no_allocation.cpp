// The control cycle allocates nothing once constructed: every operator new is counted while the
// paper's controllers (SMO / ESO + contouring law + force loop) run a thousand periods.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <cmath>
#include <limits>
#include <numbers>

#include "contouring_presets.hpp"
#include "control_cycle.hpp"
#include "machine_params_toml.hpp"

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
    exc::ControlCycle cycle(p, exc::CycleConfig{}, obs, ctl);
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
  g_counting = true;
  auto* probe = new int(3);
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 1);
  delete probe;
}

}  // namespace
