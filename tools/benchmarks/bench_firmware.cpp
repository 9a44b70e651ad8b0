// Google Benchmark of the firmware's model and one control-cycle step. The full suite, with the
// side-by-side references and BENCHMARKS.md, is the performance issue's; this keeps the
// dependency found and the hot functions measured from the start.
#include <benchmark/benchmark.h>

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

void BM_ControlCycleStep(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  exc::JointPdController pd(model, exc::JointPdGains{});
  const exc::Vec3 q0(0.44, -1.31, -0.87);
  exc::ControlCycle cycle(params(), exc::CycleConfig{}, pd, exc::JointReference(q0, q0, 0.0, 1.0));
  exc::Measurement m;
  m.q = q0;
  m.p_cap = exc::Vec3::Constant(5e6);
  m.p_rod = exc::Vec3::Constant(3e6);
  cycle.reset(m);
  for (auto _ : st) {
    m.t += 1e-3;
    benchmark::DoNotOptimize(cycle.step(m));
  }
}
BENCHMARK(BM_ControlCycleStep);

}  // namespace

BENCHMARK_MAIN();
