// The sliding mode observer (eq. 4, 5, 12, 13) and the ESO baseline against the plant: a
// constant disturbance applied to a MuJoCo machine, and the same recorded closed-loop input
// (encoders, measured cylinder forces) fed to both observers.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>
#include <vector>

#include "firmware/contouring/contouring_presets.hpp"
#include "firmware/node/controller_config.hpp"
#include "firmware/observers/super_twisting_observer.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "plant_sim/plant.hpp"
#include "machine_params/sensor_scaling.hpp"

namespace {

using exc::Vec3;

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

TEST(SmoSwitchingFunction, Eq13MagnitudeDirectionAndEq5Limit) {
  const Vec3 e(0.003, -0.004, 0.0);  // |e| = 5e-3
  const Vec3 v = exc::smo_switching_function(e, 150.0, 0.3, false);
  EXPECT_NEAR(v.norm(), 150.0 * 5e-3 / (5e-3 + 0.3), 1e-12);
  EXPECT_NEAR(v.normalized().dot(e.normalized()), 1.0, 1e-15);
  EXPECT_EQ(exc::smo_switching_function(Vec3::Zero(), 150.0, 0.3, false), Vec3::Zero());
  EXPECT_EQ(exc::smo_switching_function(Vec3::Zero(), 150.0, 0.0, false), Vec3::Zero()) << "eq. 5 at e = 0";
  EXPECT_NEAR(exc::smo_switching_function(e, 150.0, 0.0, false).norm(), 150.0, 1e-12) << "eq. 5: |v| = eta";
  const Vec3 pj = exc::smo_switching_function(e, 150.0, 0.3, true);
  EXPECT_NEAR(pj[0], 150.0 * 0.003 / (0.003 + 0.3), 1e-12);
  EXPECT_NEAR(pj[1], -150.0 * 0.004 / (0.004 + 0.3), 1e-12);
  EXPECT_EQ(pj[2], 0.0);
}

// A machine held still by ideal cylinder forces against gravity and a constant tip wrench: the
// lumped disturbance d = M^-1 J^T F_tip is constant, the encoders quantise and add noise.
struct HeldMachineResult {
  Vec3 d, mean_d_hat, worst_error;  // rad/s^2, after the transient
  double rms_qd_hat = 0;            // rad/s, the machine being at rest
  double qd_truth = 0;              // rad/s, sum of |qd| at the end
};

HeldMachineResult estimate_on_held_machine(exc::Observer& obs, const exc::ExcavatorModel& model) {
  const auto& p = params();
  exc::plant::PlantConfig pc;
  pc.actuator = exc::plant::ActuatorMode::kIdealForce;
  pc.friction = false;
  exc::plant::Plant plant(p, pc);
  const Vec3 q0(0.3, -1.2, -0.9);
  plant.set_joint_state({q0[0], q0[1], q0[2]}, {0, 0, 0});
  const Vec3 wrench(150.0, -250.0, 15.0);
  plant.set_tip_wrench({wrench[0], wrench[1], wrench[2]});
  const Vec3 tau_tip = model.jacobian(q0).transpose() * wrench;
  const Vec3 u = (model.gravity(q0) - tau_tip).cwiseQuotient(model.actuator_jacobian(q0).diagonal());
  plant.set_cylinder_forces({u[0], u[1], u[2]});
  HeldMachineResult r;
  r.d = model.mass_matrix(q0).llt().solve(tau_tip);
  Vec3 sum = Vec3::Zero(), worst = Vec3::Zero();
  int n = 0;
  double sq_qd = 0;
  for (int k = 0; k < 2000; ++k) {
    const auto s = plant.read_sensors();
    Vec3 q;
    for (int i = 0; i < 3; ++i) q[i] = exc::encoder_counts_to_rad(s.encoder_counts[static_cast<std::size_t>(i)], p.sensors);
    if (k == 0) obs.reset(q);
    const exc::StateEstimate est = obs.update(q, u);
    if (k >= 500) {  // after the transient
      sum += est.d_hat;
      worst = worst.cwiseMax((est.d_hat - r.d).cwiseAbs());
      sq_qd += est.qd_hat.squaredNorm();
      ++n;
    }
    plant.step_for(1e-3);
  }
  r.mean_d_hat = sum / n;
  r.worst_error = worst;
  r.rms_qd_hat = std::sqrt(sq_qd / (3.0 * n));
  const auto qd_end = plant.qd();
  r.qd_truth = std::abs(qd_end[0]) + std::abs(qd_end[1]) + std::abs(qd_end[2]);
  std::printf("d %s rad/s^2; mean d_hat %s; worst |d_hat - d| %s; rms qd_hat at rest %.4f rad/s\n",
              (std::ostringstream() << r.d.transpose()).str().c_str(),
              (std::ostringstream() << r.mean_d_hat.transpose()).str().c_str(),
              (std::ostringstream() << r.worst_error.transpose()).str().c_str(), r.rms_qd_hat);
  return r;
}

void expect_constant_d_estimated(const HeldMachineResult& r, double worst_share) {
  EXPECT_LT(r.qd_truth, 1e-3) << "the machine stays put";
  const double scale = r.d.cwiseAbs().maxCoeff();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.mean_d_hat[i], r.d[i], 0.01 * scale) << "joint " << i;  // 1 % of |d|
    EXPECT_LT(r.worst_error[i], worst_share * scale) << "joint " << i;
  }
}

TEST(SlidingModeObserver, ConstantDisturbanceOnTheMujocoPlantIsEstimated) {
  const exc::ExcavatorModel model(params());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  const HeldMachineResult r = estimate_on_held_machine(smo, model);
  expect_constant_d_estimated(r, 0.1);  // noise: 10 %
  EXPECT_LT(r.rms_qd_hat, 0.02) << "encoder noise through eta/eps_v";
}

// The chatter-free variants on the same machine: the same mean and less noise in d_hat than Table
// 2's SMO; the filtered and the adaptive SMO's velocity is quieter too.
TEST(ChatterFreeObservers, ConstantDisturbanceOnTheMujocoPlantIsEstimatedWithLessNoise) {
  const exc::ExcavatorModel model(params());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  const HeldMachineResult table2 = estimate_on_held_machine(smo, model);
  exc::SlidingModeObserver filtered(model, exc::filtered_smo_config(exc::ControllerConfig{}.smo_output_filter), 1e-3);
  exc::SlidingModeObserver adaptive(model, exc::adaptive_smo_config(exc::ControllerConfig{}.smo_adaptive), 1e-3);
  exc::SuperTwistingObserver sto(model, exc::SuperTwistingObserverConfig{}, 1e-3);
  for (exc::Observer* o : {static_cast<exc::Observer*>(&filtered), static_cast<exc::Observer*>(&adaptive),
                           static_cast<exc::Observer*>(&sto)}) {
    const HeldMachineResult r = estimate_on_held_machine(*o, model);
    expect_constant_d_estimated(r, 0.1);
    EXPECT_LT(r.worst_error.maxCoeff(), table2.worst_error.maxCoeff());
    if (o != &sto) {  // the STO's velocity is no quieter
      EXPECT_LT(r.rms_qd_hat, table2.rms_qd_hat);
    }
  }
}

TEST(SuperTwistingObserver, InjectionIsSignedPowerOfEachJointsError) {
  const Vec3 e(8e-3, -2.7e-5, 0.0);
  const Vec3 v = exc::sto_injection(e, 5.0, 2.0 / 3.0);
  EXPECT_NEAR(v[0], 5.0 * std::pow(8e-3, 2.0 / 3.0), 1e-14);  // 5 * 0.04
  EXPECT_NEAR(v[1], -5.0 * std::pow(2.7e-5, 2.0 / 3.0), 1e-14);
  EXPECT_EQ(v[2], 0.0);
  EXPECT_EQ(exc::sto_injection(e, 3.0, 0.0), Vec3(3.0, -3.0, 0.0)) << "(O3): c sgn(e)";
}

// Without model error or noise (the model's own motion under a disturbance whose rate is below
// L), Levant's terms alone (no linear part) converge: the differentiator is exact but for the
// Euler discretisation's error.
TEST(SuperTwistingObserver, LevantsTermsAloneAreExactOnAModelMotionWithABoundedRateDisturbance) {
  const exc::ExcavatorModel model(params());
  auto worst_after = [&](double dt) {
    exc::SuperTwistingObserverConfig cfg;
    cfg.linear_bandwidth = 0.0;
    cfg.disturbance_rate_bound = 50.0;  // rad/s^3; |d'| below is at most 8
    exc::SuperTwistingObserver sto(model, cfg, dt);
    Vec3 q(0.3, -1.2, -0.9), qd = Vec3::Zero();
    sto.reset(q);
    double worst_d = 0, worst_v = 0;
    const int steps = static_cast<int>(std::lround(3.0 / dt));
    for (int k = 0; k <= steps; ++k) {
      const double t = k * dt;
      const Vec3 d = Vec3(4.0, -3.0, 2.0) * std::sin(2.0 * t);  // rad/s^2
      const Vec3 u = model.gravity(q).cwiseQuotient(model.actuator_jacobian(q).diagonal());  // gravity held
      const exc::StateEstimate est = sto.update(q, u);
      if (t >= 2.0) {
        worst_d = std::max(worst_d, (est.d_hat - d).cwiseAbs().maxCoeff());
        worst_v = std::max(worst_v, (est.qd_hat - qd).cwiseAbs().maxCoeff());
      }
      for (int j = 0; j < 10; ++j) {  // truth: semi-implicit Euler, 10 substeps, u held
        const Vec3 dj = Vec3(4.0, -3.0, 2.0) * std::sin(2.0 * (t + 0.1 * j * dt));
        qd += 0.1 * dt * (model.joint_acceleration(q, qd, u) + dj);
        q += 0.1 * dt * qd;
      }
    }
    std::printf("dt %.0e s: worst |d_hat - d| %.3g rad/s^2, |qd_hat - qd| %.3g rad/s over 2-3 s\n", dt, worst_d, worst_v);
    return worst_d;
  };
  // Exact in the limit: the error falls with the step. At 1 ms it is most of |d| (the reason
  // the observer carries linear terms; docs/controllers.md).
  const double ms = worst_after(1e-3), tenth = worst_after(1e-4), hundredth = worst_after(1e-5);
  EXPECT_LT(tenth, 0.5 * ms);
  EXPECT_LT(hundredth, 0.5 * tenth);
}

// A variant of Table 2's SMO that changes only what it reports, driven beside Table 2's over any
// motion and force: its d_hat is `expected(Table 2's d_hat)` sample for sample, and its q'_hat
// is s2 + d_hat / omega with Table 2's s2. Returns the largest d_hat difference.
template <typename Expected>
double worst_against_table2(const exc::SlidingModeObserverConfig& variant_cfg, Expected expected) {
  const exc::ExcavatorModel model(params());
  const double dt = 1e-3;
  exc::SlidingModeObserver table2(model, exc::table2_smo_config(), dt);
  exc::SlidingModeObserver variant(model, variant_cfg, dt);
  Vec3 q(0.3, -1.2, -0.9);
  table2.reset(q);
  variant.reset(q);
  const double omega = exc::table2_smo_config().omega;
  double worst = 0;
  for (int k = 0; k < 3000; ++k) {
    q += Vec3(0.2, -0.1, 0.3) * 1e-3 * std::sin(1e-2 * k);  // any motion
    const Vec3 u(1e4 * std::cos(3e-3 * k), 2e3, -5e3);
    const auto a = table2.update(q, u), b = variant.update(q, u);
    worst = std::max(worst, (b.d_hat - expected(a.d_hat)).cwiseAbs().maxCoeff());
    EXPECT_NEAR((b.qd_hat - b.d_hat / omega - (a.qd_hat - a.d_hat / omega)).norm(), 0.0, 1e-9) << "s2 is shared, k " << k;
  }
  return worst;
}

// (O4): d_hat is Table 2's through the first-order low-pass, q'_hat = s2 + v_f.
TEST(FilteredSmo, IsTable2sEstimateThroughTheLowPass) {
  const double tau = 1e-3, dt = 1e-3;
  Vec3 d_lp = Vec3::Zero();
  EXPECT_LT(worst_against_table2(exc::filtered_smo_config(tau),
                                 [&](const Vec3& d) { return d_lp += dt / (tau + dt) * (d - d_lp); }),
            1e-9);
}

// (O5): d_hat is Table 2's through the adaptive low-pass, q'_hat = s2 + d_hat / omega.
TEST(AdaptiveSmo, IsTable2sEstimateThroughTheAdaptiveLowPass) {
  const exc::AdaptiveLowPassConfig filter = exc::ControllerConfig{}.smo_adaptive;
  exc::AdaptiveLowPass3 lp(filter, 1e-3);
  EXPECT_LT(worst_against_table2(exc::adaptive_smo_config(filter), [&](const Vec3& d) { return lp.step(d); }), 1e-9);
}

// One closed-loop run (proposed controller, Case 1, hydraulics, sensor noise) recorded, then the
// same encoder angles and measured cylinder forces replayed into a fresh SMO and a fresh ESO.
struct Recording {
  std::vector<exc::Measurement> m;
  std::vector<Vec3> force, qd_true, d_true;
};

Recording record_case1() {
  const auto& p = params();
  exc::Scenario sc = exc::load_scenario(std::string(EXC_SOURCE_DIR) + "/scenarios/case1_horizontal.toml", p, "proposed");
  sc.duration = 7.0;
  Recording rec;
  exc::RunOptions opt;
  opt.on_sample = [&](const exc::Sample& s) {
    rec.m.push_back(s.m);
    rec.force.push_back(s.out.force_measured);
    rec.qd_true.push_back(s.qd_true);
    rec.d_true.push_back(s.d_true);
  };
  exc::run_lockstep(p, sc, opt);
  return rec;
}

// s from the step at sample k0 until d_hat(joint) has covered 90 % of the true jump.
double rise_time_90(const std::vector<Vec3>& d_hat, const Recording& r, std::size_t k0, int joint) {
  const double jump = r.d_true[k0 + 1][joint] - r.d_true[k0][joint];
  for (std::size_t k = k0 + 1; k < k0 + 200 && k < d_hat.size(); ++k)
    if ((d_hat[k][joint] - d_hat[k0][joint]) / jump >= 0.9) return 1e-3 * static_cast<double>(k - k0);
  return INFINITY;
}

TEST(Observers, SmoAndEsoOnTheSameRecordedInputBothConvergeAndTheSmoRisesFaster) {
  const Recording rec = record_case1();
  const exc::ExcavatorModel model(params());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  exc::ExtendedStateObserver eso(model, exc::table2_eso_config(), 1e-3);
  smo.reset(rec.m[0].q);
  eso.reset(rec.m[0].q);
  std::vector<Vec3> d_smo, d_eso;
  double sq_smo = 0, sq_eso = 0, sq_d = 0, sq_v_smo = 0, sq_v_eso = 0;
  int n = 0, nv = 0;
  for (std::size_t k = 0; k < rec.m.size(); ++k) {
    const auto a = smo.update(rec.m[k].q, rec.force[k]);
    const auto b = eso.update(rec.m[k].q, rec.force[k]);
    d_smo.push_back(a.d_hat);
    d_eso.push_back(b.d_hat);
    const double t = rec.m[k].t;
    if (t >= 0.5) {
      sq_v_smo += (a.qd_hat - rec.qd_true[k]).squaredNorm();
      sq_v_eso += (b.qd_hat - rec.qd_true[k]).squaredNorm();
      ++nv;
    }
    if (t >= 1.0 && t < 1.95) {  // moving, before the first step: steady estimation
      sq_smo += (a.d_hat - rec.d_true[k]).squaredNorm();
      sq_eso += (b.d_hat - rec.d_true[k]).squaredNorm();
      sq_d += rec.d_true[k].squaredNorm();
      ++n;
    }
  }
  const double rel_smo = std::sqrt(sq_smo / sq_d), rel_eso = std::sqrt(sq_eso / sq_d);
  const double v_smo = std::sqrt(sq_v_smo / (3.0 * nv)), v_eso = std::sqrt(sq_v_eso / (3.0 * nv));
  std::printf("steady d estimate, rms error / rms d over 1.0-1.95 s: SMO %.3f, ESO %.3f\n", rel_smo, rel_eso);
  std::printf("velocity estimate rms error after 0.5 s: SMO %.4f rad/s, ESO %.4f rad/s\n", v_smo, v_eso);
  EXPECT_LT(rel_smo, 0.15);
  EXPECT_LT(rel_eso, 0.15);
  EXPECT_LT(v_smo, 0.05);
  for (double ts : {2.0, 4.0, 6.0}) {
    const auto k0 = static_cast<std::size_t>(std::lround(ts * 1000.0));
    const int joint = 2;  // the bucket carries the largest jump of every step
    const double a = rise_time_90(d_smo, rec, k0, joint), b = rise_time_90(d_eso, rec, k0, joint);
    std::printf("step at %.0f s, bucket d jump %.0f rad/s^2: 90 %% rise SMO %.0f ms, ESO %.0f ms\n", ts,
                rec.d_true[k0 + 1][joint] - rec.d_true[k0][joint], a * 1e3, b * 1e3);
    EXPECT_LT(a, b) << "step at " << ts << " s";
    EXPECT_LT(b, 0.1) << "the ESO converges too";
  }
}

}  // namespace

namespace {

// The variants on the recorded input of Case 1: the steady d estimate as good as the others'
// (the same 15 % of rms d), with d_hat moving less per period than Table 2's.
TEST(ChatterFreeObservers, OnTheRecordedInputDHatIsAsGoodAndMovesLess) {
  const Recording rec = record_case1();
  const exc::ExcavatorModel model(params());
  exc::SlidingModeObserver table2(model, exc::table2_smo_config(), 1e-3);
  exc::SlidingModeObserver filtered(model, exc::filtered_smo_config(exc::ControllerConfig{}.smo_output_filter), 1e-3);
  exc::SlidingModeObserver adaptive(model, exc::adaptive_smo_config(exc::ControllerConfig{}.smo_adaptive), 1e-3);
  exc::SuperTwistingObserver sto(model, exc::SuperTwistingObserverConfig{}, 1e-3);
  const std::array<exc::Observer*, 4> obs{&table2, &filtered, &adaptive, &sto};
  const std::array<const char*, 4> names{"table2", "smo_filtered", "smo_adaptive", "super_twisting"};
  std::array<double, 4> sq{}, travel{};
  std::array<Vec3, 4> last{};
  double sq_d = 0;
  for (exc::Observer* o : obs) o->reset(rec.m[0].q);
  for (std::size_t k = 0; k < rec.m.size(); ++k) {
    const double t = rec.m[k].t;
    const bool steady = t >= 1.0 && t < 1.95;
    if (steady) sq_d += rec.d_true[k].squaredNorm();
    for (std::size_t i = 0; i < obs.size(); ++i) {
      const Vec3 d_hat = obs[i]->update(rec.m[k].q, rec.force[k]).d_hat;
      if (steady) {
        sq[i] += (d_hat - rec.d_true[k]).squaredNorm();
        travel[i] += (d_hat - last[i]).cwiseAbs().sum();
      }
      last[i] = d_hat;
    }
  }
  for (std::size_t i = 0; i < obs.size(); ++i)
    std::printf("%-15s steady d: rms error / rms d %.3f, d_hat travel %.0f rad/s^2 over 0.95 s\n", names[i],
                std::sqrt(sq[i] / sq_d), travel[i]);
  for (std::size_t i = 1; i < obs.size(); ++i) {
    EXPECT_LT(std::sqrt(sq[i] / sq_d), 0.15) << names[i];
    EXPECT_LT(travel[i], travel[0]) << names[i];
  }
}

// The closed loop, Case 1 in full (proposed law, hydraulics, sensor noise): the filtered SMO keeps
// every bound and the boom spool travels at most half as far as with Table 2's SMO.
TEST(ChatterFreeObservers, FilteredSmoInTheClosedLoopKeepsTheBoundsWithHalfTheSpoolTravel) {
  const auto& p = params();
  const std::string file = std::string(EXC_SOURCE_DIR) + "/scenarios/case1_horizontal.toml";
  exc::Scenario table2 = exc::load_scenario(file, p, "proposed");
  exc::Scenario filtered = table2;
  filtered.controller.observer = exc::ObserverChoice::kFilteredSmo;
  const exc::RunSummary a = exc::run_lockstep(p, table2, {}), b = exc::run_lockstep(p, filtered, {});
  std::printf("boom spool travel %.0f /s (Table 2) -> %.0f /s (smo_filtered); max |eps_n| %.3f -> %.3f mm\n",
              a.spool_total_variation_per_s[0], b.spool_total_variation_per_s[0], a.max_abs_eps[0] * 1e3,
              b.max_abs_eps[0] * 1e3);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(b.bound_violations[i], 0u) << "error " << i;
  EXPECT_LT(b.spool_total_variation_per_s[0], 0.5 * a.spool_total_variation_per_s[0]);
}

// The closed loop, both cases in full (proposed law, hydraulics, sensor noise, seed 1): the
// adaptive SMO keeps every bound with the boom spool travelling at most a fifth as far as with
// Table 2's SMO, and max |eps_n| within 1.2x of Table 2's (docs/controllers.md).
TEST(ChatterFreeObservers, AdaptiveSmoInTheClosedLoopKeepsTheBoundsWithAFifthOfTheSpoolTravel) {
  const auto& p = params();
  for (const char* name : {"case1_horizontal", "case2_slope45"}) {
    const std::string file = std::string(EXC_SOURCE_DIR) + "/scenarios/" + name + ".toml";
    exc::Scenario table2 = exc::load_scenario(file, p, "proposed");
    exc::Scenario adaptive = table2;
    adaptive.controller.observer = exc::ObserverChoice::kAdaptiveSmo;
    const exc::RunSummary a = exc::run_lockstep(p, table2, {}), b = exc::run_lockstep(p, adaptive, {});
    std::printf("%s: boom spool travel %.0f /s (Table 2) -> %.0f /s (smo_adaptive); max |eps_n| %.3f -> %.3f mm\n", name,
                a.spool_total_variation_per_s[0], b.spool_total_variation_per_s[0], a.max_abs_eps[0] * 1e3,
                b.max_abs_eps[0] * 1e3);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(b.bound_violations[i], 0u) << name << " error " << i;
    EXPECT_LT(b.spool_total_variation_per_s[0], 0.2 * a.spool_total_variation_per_s[0]) << name;
    EXPECT_LT(b.max_abs_eps[0], 1.2 * a.max_abs_eps[0]) << name;
  }
}

}  // namespace
