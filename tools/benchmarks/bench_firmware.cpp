// Google Benchmark of the firmware's model and one control-cycle step. The full suite, with the
// side-by-side references and BENCHMARKS.md, is the performance issue's; this keeps the
// dependency found and the hot functions measured from the start.
#include <benchmark/benchmark.h>

#include "contouring_presets.hpp"
#include "control_cycle.hpp"
#include "excavator_model.hpp"
#include "joint_pd_controller.hpp"
#include "machine_params_toml.hpp"

namespace {

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

void BM_MassMatrix(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q(0.4, -1.3, -0.9);
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.mass_matrix(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_MassMatrix);

void BM_CoriolisGravity(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q(0.4, -1.3, -0.9);
  const exc::Vec3 qd(0.1, -0.2, 0.3);
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.coriolis(q, qd) + m.gravity(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_CoriolisGravity);

void BM_JacobianAndRate(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q(0.4, -1.3, -0.9);
  const exc::Vec3 qd(0.1, -0.2, 0.3);
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.jacobian(q));
    benchmark::DoNotOptimize(m.jacobian_dot(q, qd));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_JacobianAndRate);

// t runs from t_from; with t_to > t_from it wraps back there (to stay on one part of a path).
void run_cycle(benchmark::State& st, exc::Observer& obs, exc::Controller& ctl, const exc::Vec3& q0,
               double t_from = 0.0, double t_to = 0.0) {
  exc::ControlCycle cycle(params(), exc::CycleConfig{}, obs, ctl);
  exc::Measurement m;
  m.q = q0;
  m.p_cap = exc::Vec3::Constant(5e6);
  m.p_rod = exc::Vec3::Constant(3e6);
  m.t = t_from;
  cycle.reset(m);
  for (auto _ : st) {
    m.t += 1e-3;
    if (t_to > t_from && m.t > t_to) m.t = t_from;
    benchmark::DoNotOptimize(cycle.step(m));
  }
}

void BM_ControlCycleStep(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::Vec3 q0(0.44, -1.31, -0.87);
  exc::JointPdController pd(model, exc::JointPdGains{}, exc::JointReference(q0, q0, 0.0, 1.0));
  exc::DifferenceVelocityEstimator diff(1e-3, 5e-3);
  run_cycle(st, diff, pd, q0);
}
BENCHMARK(BM_ControlCycleStep);

// The paper's proposed controller: SMO + TCF/BLF on all three errors, Table 2 gains.
void BM_ProposedCycleStep(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  exc::LineContour c;
  c.start = exc::Vec2(2.3, -0.4);
  c.travel = -0.8;
  c.duration = 8.0;
  c.phi = -100.0 * 3.14159265358979 / 180.0;
  const exc::Vec3 q0 = *model.inverse_kinematics(c.at(0.0).r);
  const exc::BoundFunction bn{0.02, 0.003, 2.0}, bt{0.05, 0.01, 2.0}, bp{0.1, 0.02, 2.0};
  exc::ContouringController ctl(
      model, c, exc::table2_contouring_config(exc::ContouringPreset::kProposed, {bn, bt, bp}, 1e-6));
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  run_cycle(st, smo, ctl, q0);
}
BENCHMARK(BM_ProposedCycleStep);

// The trench pass's path (scenarios/trench_pass.toml): legs, arcs and clothoids.
exc::PathContour trench_path() {
  const exc::Vec2 w[] = {exc::Vec2(2.35, -0.30), exc::Vec2(2.00, -0.65), exc::Vec2(1.70, -0.65), exc::Vec2(1.40, -0.35)};
  exc::PathContour c;
  c.geometry.build(w, 4, 0.15, 0.06);
  c.profile = exc::SpeedProfile{0.5, c.geometry.length(), 0.12, 1.0};
  c.phi = -100.0 * 3.14159265358979 / 180.0;
  return c;
}

// The reference alone: a line (closed form) and a path on a clothoid (10-point quadrature).
void BM_LineReference(benchmark::State& st) {
  exc::LineContour c;
  c.start = exc::Vec2(2.3, -0.4);
  c.travel = -0.8;
  c.duration = 8.0;
  double t = 3.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(c.at(t));
    t += 1e-9;
  }
}
BENCHMARK(BM_LineReference);

void BM_PathReferenceOnAClothoid(benchmark::State& st) {
  const exc::PathContour c = trench_path();
  double t = 4.5;  // the first corner's entry clothoid
  for (auto _ : st) {
    benchmark::DoNotOptimize(c.at(t));
    t += 1e-9;
  }
}
BENCHMARK(BM_PathReferenceOnAClothoid);

// The proposed controller on the trench pass's first corner, moving task frame.
void BM_ProposedCycleStepOnACorner(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::Contour c(trench_path());
  const exc::Vec3 q0 = *model.inverse_kinematics(c.at(4.4).r);
  const exc::BoundFunction bn{0.02, 0.003, 2.0}, bt{0.05, 0.01, 2.0}, bp{0.1, 0.02, 2.0};
  exc::ContouringController ctl(
      model, c, exc::table2_contouring_config(exc::ContouringPreset::kProposed, {bn, bt, bp}, 1e-6));
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  run_cycle(st, smo, ctl, q0, 4.4, 5.8);
}
BENCHMARK(BM_ProposedCycleStepOnACorner);

}  // namespace

BENCHMARK_MAIN();
