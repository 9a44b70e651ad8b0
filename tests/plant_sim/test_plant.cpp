// Plant-level properties: energy conservation of the multibody part, the tip wrench and the true
// disturbance against the firmware's independent model, sensors against the firmware's scaling.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "firmware/model/excavator_model.hpp"
#include "machine_params/machine_params_toml.hpp"
#include <mujoco/mujoco.h>

#include "plant_sim/plant.hpp"
#include "machine_params/sensor_scaling.hpp"

namespace {

using exc::plant::ActuatorMode;
using exc::plant::Plant;
using exc::plant::PlantConfig;

exc::MachineParams params() { return exc::load_machine_params(exc::default_machine_params_path()); }

// Frictionless, unactuated, no end stops: a free triple pendulum released from a working pose
// swings chaotically for 10 s (peak kinetic energy about 1 kJ).
struct EnergyRun {
  double worst, end, ke_peak;
};
EnergyRun energy_run(bool rk4) {
  PlantConfig cfg;
  cfg.actuator = ActuatorMode::kNone;
  cfg.friction = false;
  cfg.mjcf.joint_limits = false;
  Plant plant(params(), cfg);
  plant.set_joint_state({0.4, -1.2, -0.8}, {0.0, 0.0, 0.0});
  if (rk4) plant.mj_model_mutable()->opt.integrator = mjINT_RK4;
  const double e0 = plant.energy();
  EnergyRun r{0, 0, 0};
  for (int k = 0; k < 100000; ++k) {
    if (rk4) {
      mj_step(plant.mj_model(), plant.mj_data());  // nothing applied: qfrc_applied stays zero
    } else {
      plant.step();
    }
    if (k % 10 == 0) {
      r.worst = std::max(r.worst, std::abs(plant.energy() - e0));
      r.ke_peak = std::max(r.ke_peak, plant.mj_data()->energy[1]);
    }
  }
  r.end = plant.energy() - e0;
  std::printf("%s: peak kinetic energy %.1f J, worst |E - E0| %.3g J (%.2e of it), end %.3g J\n",
              rk4 ? "RK4" : "plant step (Euler)", r.ke_peak, r.worst, r.worst / r.ke_peak, r.end);
  return r;
}

// The multibody model itself conserves energy: with RK4 (error O(dt^4)) at the plant's 0.1 ms step
// the excursion is ~1e-8 of the peak kinetic energy; we require 1e-7. A leak in the model (a wrong
// inertia, a stray damping or armature) would show here.
TEST(PlantEnergy, FrictionlessUnactuatedMultibodyConservesEnergy) {
  const EnergyRun r = energy_run(true);
  ASSERT_GT(r.ke_peak, 100.0);  // the arm really swung
  EXPECT_LT(r.worst, 1e-7 * r.ke_peak);
}

// The plant steps with MuJoCo's semi-implicit Euler (mj_step1/mj_step2, needed to apply the
// hydraulic forces between the two halves). Its energy error is first order, bounded by about
// dt x omega x KE; the whip of this chaotic swing reaches omega ~ 50 rad/s, so 5e-3 of the peak
// kinetic energy; we require 1e-2. The real machine moves far slower (contours at < 1 rad/s).
TEST(PlantEnergy, PlantStepKeepsEnergyErrorFirstOrderBounded) {
  const EnergyRun r = energy_run(false);
  ASSERT_GT(r.ke_peak, 100.0);
  EXPECT_LT(r.worst, 1e-2 * r.ke_peak);
}

TEST(PlantDisturbance, TipWrenchAndTrueDisturbanceMatchTheFirmwareModel) {
  // With ideal zero cylinder forces, no friction, the true d must equal M^-1 J^T w (eq. 2 with
  // tau_f from the tip wrench alone), computed here by the firmware's independent model.
  PlantConfig cfg;
  cfg.actuator = ActuatorMode::kIdealForce;
  cfg.friction = false;
  const auto p = params();
  Plant plant(p, cfg);
  exc::ExcavatorModel model(p);
  const exc::Vec3 q(0.4, -1.3, -0.9);
  plant.set_joint_state({q[0], q[1], q[2]}, {0, 0, 0});
  plant.set_cylinder_forces({0, 0, 0});
  plant.set_tip_wrench({150.0, -250.0, 15.0});
  plant.step();
  const exc::Vec3 w(150.0, -250.0, 15.0);
  const exc::Vec3 d_expected = model.mass_matrix(q).inverse() * (model.jacobian(q).transpose() * w);
  const auto d = plant.true_disturbance();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(d[static_cast<std::size_t>(i)], d_expected[i], 1e-9 * d_expected.norm());
}

TEST(PlantDisturbance, FrictionEntersTheTrueDisturbance) {
  PlantConfig cfg;
  cfg.actuator = ActuatorMode::kIdealForce;
  const auto p = params();
  Plant plant(p, cfg);
  exc::ExcavatorModel model(p);
  const exc::Vec3 q(0.4, -1.3, -0.9), qd(0.1, -0.2, 0.3);
  plant.set_joint_state({q[0], q[1], q[2]}, {qd[0], qd[1], qd[2]});
  plant.step();
  const auto ff = plant.friction_forces();
  const exc::Vec3 tau = -model.actuator_jacobian(q).transpose() * exc::Vec3(ff[0], ff[1], ff[2]);
  const exc::Vec3 d_expected = model.mass_matrix(q).inverse() * tau;
  const auto d = plant.true_disturbance();
  ASSERT_GT(d_expected.norm(), 1.0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(d[static_cast<std::size_t>(i)], d_expected[i], 1e-9 * d_expected.norm());
}

TEST(PlantHold, BalancedPressuresHoldThePoseAtRest) {
  Plant plant(params(), PlantConfig{});
  plant.set_joint_state({0.44, -1.31, -0.87}, {0, 0, 0});
  plant.balance_pressures_for_rest();
  plant.set_valve_commands({0, 0, 0});
  plant.step_for(0.05);
  for (double v : plant.qd()) EXPECT_LT(std::abs(v), 0.01);
}

TEST(Sensors, EncoderAndPressureCountsDecodeWithinResolution) {
  auto p = params();
  p.sensors.encoder_noise_counts = 0.0;
  p.sensors.pressure_noise = 0.0;
  exc::plant::Sensors s(p.sensors, 1);
  const double res = p.sensors.encoder_resolution();
  for (double q : {-3.0, -1.3, 0.0, 0.4, 2.9}) {
    EXPECT_NEAR(exc::encoder_counts_to_rad(s.encoder(q), p.sensors), q, 0.5 * res + 1e-15);
  }
  EXPECT_NEAR(res, 2 * M_PI / 131072, 1e-18);
  const double pres = p.sensors.pressure_resolution();
  for (double pa : {0.0, 1e5, 7.3e6, 14e6}) EXPECT_NEAR(exc::pressure_counts_to_pa(s.pressure(pa), p.sensors), pa, 0.5 * pres + 1e-9);
  EXPECT_EQ(s.pressure(-1e6), 0u);           // saturates at the range ends
  EXPECT_EQ(s.pressure(1e9), 65535u);
}

TEST(Sensors, NoiseIsSeededAndHasTheStatedSigma) {
  const auto p = params();
  exc::plant::Sensors a(p.sensors, 9), b(p.sensors, 9), c(p.sensors, 10);
  double sum = 0, sum2 = 0;
  bool differs = false;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const auto ca = a.pressure(10e6);
    EXPECT_EQ(ca, b.pressure(10e6));
    differs = differs || ca != c.pressure(10e6);
    const double e = exc::pressure_counts_to_pa(ca, p.sensors) - 10e6;
    sum += e;
    sum2 += e * e;
  }
  EXPECT_TRUE(differs);
  const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sigma, p.sensors.pressure_noise, 0.03 * p.sensors.pressure_noise);
}

}  // namespace

namespace {

// plant_truth.payload_*: soil welded to the bucket. MuJoCo then needs, to hold a pose, the
// firmware model's gravity torques plus the payload's, m g dy_p/dq (finite differences of the
// payload point's height, from the firmware's kinematics); without the payload's share the
// machine sags.
TEST(PlantPayload, HoldingThePoseNeedsThePayloadsGravityTorque) {
  auto p = params();
  p.plant_truth.payload_mass = 4.5;  // half the bucket's mass
  p.plant_truth.payload_com = {0.25, 0.12};
  p.plant_truth.payload_izz = 0.02;
  const exc::ExcavatorModel model(p);  // the firmware's: no payload
  const exc::Vec3 q(0.4, -1.3, -0.9);
  const double length3 = p.links[2].length;
  auto payload_height = [&](const exc::Vec3& qq) {
    const exc::Vec3 tip = model.forward_kinematics(qq);  // x, y, phi of the bucket tip
    const double c = std::cos(tip[2]), s = std::sin(tip[2]);
    const double pivot_y = tip[1] - length3 * s;
    return pivot_y + s * p.plant_truth.payload_com[0] + c * p.plant_truth.payload_com[1];
  };
  exc::Vec3 tau_payload;
  for (int i = 0; i < 3; ++i) {
    exc::Vec3 dq = exc::Vec3::Zero();
    dq[i] = 1e-6;
    tau_payload[i] = p.plant_truth.payload_mass * p.gravity * (payload_height(q + dq) - payload_height(q - dq)) / 2e-6;
  }
  auto sag = [&](const exc::Vec3& tau) {
    PlantConfig cfg;
    cfg.actuator = ActuatorMode::kIdealForce;
    cfg.friction = false;
    Plant plant(p, cfg);
    plant.set_joint_state({q[0], q[1], q[2]}, {0, 0, 0});
    const exc::Vec3 u = tau.cwiseQuotient(model.actuator_jacobian(q).diagonal());
    plant.set_cylinder_forces({u[0], u[1], u[2]});
    plant.step_for(0.02);
    const auto qd = plant.qd();
    return std::abs(qd[0]) + std::abs(qd[1]) + std::abs(qd[2]);
  };
  const double with = sag(model.gravity(q) + tau_payload), without = sag(model.gravity(q));
  std::printf("payload torques %.2f %.2f %.2f N m; |qd| after 20 ms: %.2e with them, %.2e without\n", tau_payload[0],
              tau_payload[1], tau_payload[2], with, without);
  EXPECT_LT(with, 1e-6);
  EXPECT_GT(without, 1e-2);
}

// plant_truth.pressure_sensor_offset_MPa shifts every chamber pressure the sensors report.
TEST(Sensors, APressureOffsetShiftsEveryChamberReading) {
  auto p = params();
  p.sensors.pressure_noise = 0.0;
  Plant a(p, PlantConfig{});
  p.plant_truth.pressure_sensor_offset = 0.3e6;
  Plant b(p, PlantConfig{});
  for (Plant* pl : {&a, &b}) {
    pl->set_joint_state({0.44, -1.31, -0.87}, {0, 0, 0});
    pl->balance_pressures_for_rest();
  }
  const auto ra = a.read_sensors(), rb = b.read_sensors();
  const double steps = 0.3e6 / p.sensors.pressure_resolution();
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(static_cast<double>(rb.p_cap_counts[i]) - ra.p_cap_counts[i], steps, 1.0) << "cap " << i;
    EXPECT_NEAR(static_cast<double>(rb.p_rod_counts[i]) - ra.p_rod_counts[i], steps, 1.0) << "rod " << i;
  }
}

// The plant sizes MuJoCo's data itself (the automatic sizes are 13 MB, zeroed at start-up): at
// most 8 constraint rows and a stack of 100000 numbers. A stack too small would stop MuJoCo
// with an error; too few rows would drop constraints with a warning. Released unactuated, the
// links fall into their end stops (joint limit rows, the largest work a step does): no warning
// comes, and the most a step used stays a hundredth of the stack.
TEST(PlantMujoco, ItsSizesHoldStepsAtTheEndStopsWithRoomToSpare) {
  PlantConfig cfg;
  cfg.actuator = ActuatorMode::kNone;
  cfg.friction = false;
  Plant plant(params(), cfg);
  plant.set_joint_state({0.4, -1.2, -0.8}, {0.0, 0.0, 0.0});
  int constrained = 0, most_rows = 0;
  for (int k = 0; k < 20000; ++k) {
    plant.step();
    constrained += plant.mj_data()->nefc > 0 ? 1 : 0;
    most_rows = std::max(most_rows, plant.mj_data()->nefc);
  }
  const mjModel* m = plant.mj_model();
  const mjData* d = plant.mj_data();
  std::printf("steps with end-stop rows: %d of 20000, at most %d rows of %d; stack peak %d of %d numbers\n",
              constrained, most_rows, static_cast<int>(m->njmax), static_cast<int>(d->maxuse_stack),
              static_cast<int>(m->nstack));
  EXPECT_GT(constrained, 1000);  // the end stops were really in use
  EXPECT_EQ(m->nstack, 100000);  // the MJCF's <size>, not the automatic sizes
  EXPECT_EQ(m->njmax, 8);
  EXPECT_LE(most_rows, 3);       // one row per joint
  for (int w = 0; w < mjNWARNING; ++w) EXPECT_EQ(d->warning[w].number, 0) << "MuJoCo warning " << w;  // CNSTRFULL among them
  EXPECT_LT(d->maxuse_stack, m->nstack / 100);
}

}  // namespace
