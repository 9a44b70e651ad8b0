// Our hydraulics against hand derivations: a blocked cylinder's pressure build-up, the reliefs,
// the cavitation floor, friction.
#include <gtest/gtest.h>

#include <cmath>

#include "plant_sim/hydraulics.hpp"
#include "machine_params/machine_params_toml.hpp"

namespace {

using exc::plant::CylinderHydraulicState;
using exc::plant::HydraulicChannel;
using exc::plant::HydraulicSupply;

class HydraulicsTest : public ::testing::Test {
 protected:
  exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  exc::PlantTruth nominal{};  // all factors 1: the datasheet values
  const double dt = 1e-4;
};

TEST_F(HydraulicsTest, BlockedCylinderBuildsPressureAtBetaQOverV) {
  // Spool held open at x, cylinder blocked (y' = 0), supply held at ps, no leakage:
  //   p' = beta/V kv x sqrt(ps - p)  =>  sqrt(ps - p(t)) = sqrt(ps - p0) - (beta kv x / 2V) t.
  p.valve.leakage = 0.0;  // the closed form has none; leakage is checked below
  HydraulicChannel ch(p.cylinders[0], p, nominal);
  const double x = 0.2, ps = 14e6, p0 = 2e6, y = 0.5 * p.cylinders[0].stroke;
  ch.set_state(CylinderHydraulicState{x, p0, p0});
  const double V = ch.chamber_volume_cap(y);
  const double c = p.supply.bulk_modulus * p.valve.kv() * x / V;
  // Initial rate, from the derivative the model reports.
  const double rate0 = ch.pressure_rates(y, 0.0, ps)[0];
  const double q0 = p.valve.kv() * x * std::sqrt(ps - p0);
  EXPECT_NEAR(rate0, p.supply.bulk_modulus * q0 / V, 2e-3 * rate0);  // regularisation: < 0.2 % at 120 bar drop
  double t = 0, worst = 0;
  while (true) {
    const double analytic_root = std::sqrt(ps - p0) - 0.5 * c * t;
    if (analytic_root * analytic_root < 20 * p.valve.laminar_transition) break;  // stop before the laminar zone
    const double analytic = ps - analytic_root * analytic_root;
    worst = std::max(worst, std::abs(ch.state().p_cap - analytic) / (ps - p0));
    ch.step(dt, x, y, 0.0, ps);
    t += dt;
  }
  EXPECT_GT(t, 0.005);
  EXPECT_LT(worst, 5e-3) << "explicit integration vs the closed form, relative to the 12 MPa rise";
}

TEST_F(HydraulicsTest, LeakageFlowsFromHighToLowChamber) {
  HydraulicChannel ch(p.cylinders[0], p, nominal);
  const double y = 0.5 * p.cylinders[0].stroke;
  ch.set_state(CylinderHydraulicState{0.0, 10e6, 2e6});
  const auto r = ch.pressure_rates(y, 0.0, 14e6);
  const double q_leak = p.valve.leakage * 8e6;
  EXPECT_NEAR(r[0], -p.supply.bulk_modulus / ch.chamber_volume_cap(y) * q_leak, 1e-9 * std::abs(r[0]));
  EXPECT_NEAR(r[1], p.supply.bulk_modulus / ch.chamber_volume_rod(y) * q_leak, 1e-9 * std::abs(r[1]));
}

TEST_F(HydraulicsTest, MainReliefCapsTheSupplyAndTheBlockedChamber) {
  HydraulicChannel ch(p.cylinders[0], p, nominal);
  HydraulicSupply supply(p, nominal);
  const double y = 0.5 * p.cylinders[0].stroke;
  ch.set_state(CylinderHydraulicState{0.0, 1e6, 1e6});
  double p_max = 0;
  for (int k = 0; k < 20000; ++k) {  // 2 s, spool fully open towards the cap side
    const double drawn = ch.step(dt, 1.0, y, 0.0, supply.pressure());
    supply.step(dt, drawn);
    p_max = std::max(p_max, ch.state().p_cap);
  }
  const double cap = p.supply.relief_pressure + p.supply.relief_override;  // full pump flow over the relief
  EXPECT_LE(p_max, cap * 1.001);
  EXPECT_GT(ch.state().p_cap, p.supply.relief_pressure);  // it did reach the relief setting
  EXPECT_NEAR(supply.relief_flow(), p.supply.pump_flow, 0.01 * p.supply.pump_flow);  // all flow over the relief
  EXPECT_NEAR(ch.state().p_rod, p.supply.tank_pressure, 2e4);  // rod side drained to tank
}

TEST_F(HydraulicsTest, PortReliefCapsACompressedClosedChamber) {
  // Valve closed, the rod driven out at 50 mm/s: the rod chamber is compressed at beta A2 y'/V2
  // until its port relief opens; the cap chamber expands down to the cavitation floor.
  HydraulicChannel ch(p.cylinders[1], p, nominal);
  const double yd = 0.05;
  double y = 0.3 * p.cylinders[1].stroke;
  ch.set_state(CylinderHydraulicState{0.0, 3e6, 3e6});
  const double rate0 = ch.pressure_rates(y, yd, 14e6)[1];
  const double expected0 = p.supply.bulk_modulus * ch.area_rod() * yd / ch.chamber_volume_rod(y) -
                           p.supply.bulk_modulus / ch.chamber_volume_rod(y) * p.valve.leakage * 0.0;
  EXPECT_NEAR(rate0, expected0, 1e-9 * expected0);
  double p_max = 0, p_min = 1e9;
  for (int k = 0; k < 10000 && y < p.cylinders[1].stroke; ++k) {
    ch.step(dt, 0.0, y, yd, 14e6);
    y += yd * dt;
    p_max = std::max(p_max, ch.state().p_rod);
    p_min = std::min(p_min, ch.state().p_cap);
  }
  const double relief_flow = ch.area_rod() * yd;
  const double override = p.supply.port_relief_override * relief_flow / p.valve.rated_flow;
  EXPECT_GT(p_max, p.supply.port_relief_pressure);
  EXPECT_LE(p_max, (p.supply.port_relief_pressure + override) * 1.01);
  EXPECT_GE(p_min, p.supply.cavitation_pressure);
  EXPECT_NEAR(p_min, p.supply.cavitation_pressure, 1.0);
}

TEST_F(HydraulicsTest, SpoolIsFirstOrderAndSaturates) {
  HydraulicChannel ch(p.cylinders[2], p, nominal);
  ch.set_state(CylinderHydraulicState{0.0, 2e6, 2e6});
  const double tau = p.valve.spool_time_constant;
  const int n = static_cast<int>(std::lround(tau / dt));
  for (int k = 0; k < n; ++k) ch.step(dt, 0.5, 0.1, 0.0, 14e6);
  EXPECT_NEAR(ch.state().spool, 0.5 * (1 - std::exp(-1.0)), 1e-9);  // 63 % after one time constant
  for (int k = 0; k < 2000; ++k) ch.step(dt, 5.0, 0.1, 0.0, 14e6);
  EXPECT_NEAR(ch.state().spool, 1.0, 1e-12);  // command clamped to 1, travel approaches it
  EXPECT_LE(ch.state().spool, 1.0);
  ch.step(dt, std::nan(""), 0.1, 0.0, 14e6);  // a non-finite command is taken as neutral
  EXPECT_LT(ch.state().spool, 1.0);
}

TEST_F(HydraulicsTest, FrictionOpposesMotionWithStribeckPeak) {
  HydraulicChannel ch(p.cylinders[0], p, nominal);
  const auto& c = p.cylinders[0];
  EXPECT_DOUBLE_EQ(ch.friction_force(0.0), 0.0);
  EXPECT_GT(ch.friction_force(0.01), 0.0);
  EXPECT_LT(ch.friction_force(-0.01), 0.0);
  EXPECT_NEAR(ch.friction_force(0.2), c.coulomb_friction + c.viscous_friction * 0.2, 1e-6);
  // Breakaway above Coulomb at low speed.
  EXPECT_GT(ch.friction_force(0.004), c.coulomb_friction + c.viscous_friction * 0.004);
}

}  // namespace

namespace {

// plant_truth.valve_dead_band: overlapped lands open nothing within the band, then the opening
// grows linearly to full at full travel: spool 0.6 with a 0.2 band meters as spool 0.5 without.
TEST_F(HydraulicsTest, ADeadBandOpensNothingWithinItThenScalesTheOpening) {
  exc::PlantTruth lapped{};
  lapped.valve_dead_band = 0.2;
  HydraulicChannel with(p.cylinders[0], p, lapped), without(p.cylinders[0], p, nominal);
  const double y = 0.5 * p.cylinders[0].stroke, ps = 14e6;
  for (double x : {-0.19, 0.0, 0.15, 0.2}) {
    with.set_state(CylinderHydraulicState{x, 6e6, 3e6});
    without.set_state(CylinderHydraulicState{0.0, 6e6, 3e6});
    const auto a = with.pressure_rates(y, 0.0, ps), b = without.pressure_rates(y, 0.0, ps);
    EXPECT_EQ(a[0], b[0]) << "spool " << x << ": as closed (leakage only)";
    EXPECT_EQ(a[1], b[1]) << "spool " << x;
  }
  for (double x : {0.6, -0.6, 1.0}) {
    with.set_state(CylinderHydraulicState{x, 6e6, 3e6});
    without.set_state(CylinderHydraulicState{(std::abs(x) - 0.2) / 0.8 * (x > 0 ? 1 : -1), 6e6, 3e6});
    const auto a = with.pressure_rates(y, 0.0, ps), b = without.pressure_rates(y, 0.0, ps);
    EXPECT_NEAR(a[0], b[0], 1e-9 * std::abs(b[0])) << "spool " << x;
    EXPECT_NEAR(a[1], b[1], 1e-9 * std::abs(b[1])) << "spool " << x;
    EXPECT_NEAR(with.step(dt, x, y, 0.0, ps), without.step(dt, without.state().spool, y, 0.0, ps), 1e-12)
        << "the flow drawn from the supply too";
  }
}

// plant_truth.supply_pressure_factor lowers the relief's cracking pressure, and with it the
// pressure the supply settles at with nothing drawn.
TEST_F(HydraulicsTest, TheSupplyFactorLowersTheReliefSetting) {
  exc::PlantTruth worn{};
  worn.supply_pressure_factor = 0.8;
  HydraulicSupply a(p, nominal), b(p, worn);
  const double k = p.supply.pump_flow / p.supply.relief_override;
  EXPECT_NEAR(a.equilibrium_pressure(), p.supply.relief_pressure + p.supply.pump_flow / k, 1e-6);
  EXPECT_NEAR(b.equilibrium_pressure(), 0.8 * p.supply.relief_pressure + p.supply.pump_flow / k, 1e-6);
  EXPECT_NEAR(b.pressure(), b.equilibrium_pressure(), 1e-6) << "it starts there";
}

}  // namespace
