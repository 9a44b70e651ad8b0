// Google Benchmark of the firmware, function by function, and the whole controller period
// (decode + estimate + control + encode), with the same contouring law written with dynamic
// Eigen types beside the fixed-size one. Run by tools/benchmarks/run.sh, which writes
// BENCHMARKS.md; CI runs each once, briefly, and asserts no timing.
#include <benchmark/benchmark.h>

#include "firmware/contouring/contour_check.hpp"
#include "firmware/contouring/contouring_presets.hpp"
#include "firmware/cycle/control_cycle.hpp"
#include "tools/benchmarks/dynamic_law.hpp"
#include "firmware/model/excavator_model.hpp"
#include "firmware/force_loop/force_loop.hpp"
#include "protocol/frame_codec.hpp"
#include "firmware/control/joint_pd_controller.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "tools/benchmarks/node_cycle_fixture.hpp"
#include "plant_sim/plant.hpp"

namespace {

const exc::MachineParams& params() {
  static const exc::MachineParams p = exc::load_machine_params(exc::default_machine_params_path());
  return p;
}

const exc::Vec3 kQ(0.4, -1.3, -0.9), kQd(0.1, -0.2, 0.3);

// ---- model (eq. 1) ----
void BM_Model_MassMatrix(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q = kQ;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.mass_matrix(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_Model_MassMatrix);

void BM_Model_Coriolis(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q = kQ;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.coriolis(q, kQd));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_Model_Coriolis);

void BM_Model_Gravity(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q = kQ;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.gravity(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_Model_Gravity);

void BM_Model_Jacobian(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q = kQ;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.jacobian(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_Model_Jacobian);

void BM_Model_JacobianRate(benchmark::State& st) {
  const exc::ExcavatorModel m(params());
  exc::Vec3 q = kQ;
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.jacobian_dot(q, kQd));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_Model_JacobianRate);

// ---- observers ----
template <class O>
void observer_step(benchmark::State& st, O& obs) {
  exc::Vec3 q = kQ;
  obs.reset(q);
  const exc::Vec3 u(2000.0, -1500.0, 500.0);
  for (auto _ : st) {
    q[0] += 1e-6;
    benchmark::DoNotOptimize(obs.update(q, u));
  }
}

void BM_SmoStep(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  observer_step(st, smo);
}
BENCHMARK(BM_SmoStep);

void BM_EsoStep(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  exc::ExtendedStateObserver eso(model, exc::table2_eso_config(), 1e-3);
  observer_step(st, eso);
}
BENCHMARK(BM_EsoStep);

// ---- the contouring law (eq. 14-18), fixed-size firmware vs dynamic Eigen ----
exc::LineContour case1_line() {
  exc::LineContour c;
  c.start = exc::Vec2(2.3, -0.4);
  c.travel = -0.8;
  c.duration = 8.0;
  c.phi = -100.0 * 3.14159265358979 / 180.0;
  return c;
}

exc::ContouringConfig proposed_config() {
  const exc::BoundFunction bn{0.02, 0.003, 2.0}, bt{0.05, 0.01, 2.0}, bp{0.1, 0.02, 2.0};
  return exc::table2_contouring_config(exc::ContouringPreset::kProposed, {bn, bt, bp}, 1e-6);
}

void BM_ContouringLaw_FixedSize(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::LineContour c = case1_line();
  exc::ContouringController ctl(model, c, proposed_config());
  exc::ControlInput in{3.0, *model.inverse_kinematics(c.at(3.0).r), kQd, exc::Vec3(1.0, -2.0, 3.0)};
  for (auto _ : st) {
    benchmark::DoNotOptimize(ctl.update(in));
    in.t += 1e-9;
  }
}
BENCHMARK(BM_ContouringLaw_FixedSize);

void BM_ContouringLaw_DynamicEigen(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::LineContour c = case1_line();
  const exc::benchmarks::DynamicContouringLaw law(params(), c, proposed_config());
  const exc::Vec3 q = *model.inverse_kinematics(c.at(3.0).r);
  const Eigen::VectorXd qx = q, qdx = kQd, dx = exc::Vec3(1.0, -2.0, 3.0);
  double t = 3.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(law.update(t, qx, qdx, dx));
    t += 1e-9;
  }
}
BENCHMARK(BM_ContouringLaw_DynamicEigen);

// ---- force loop ----
void BM_ForceLoop(benchmark::State& st) {
  exc::ForceLoop fl(params(), exc::ForceLoopConfig{});
  exc::Vec3 f(5000.0, -3000.0, 1000.0);
  const exc::Vec3 fd(100.0, 0.0, -50.0), pc = exc::Vec3::Constant(8e6), pr = exc::Vec3::Constant(4e6);
  const exc::Vec3 y(0.2, 0.3, 0.1), yd(0.01, -0.02, 0.0);
  for (auto _ : st) {
    benchmark::DoNotOptimize(fl.spool_command(f, fd, pc, pr, y, yd));
    f[0] += 1e-6;
  }
}
BENCHMARK(BM_ForceLoop);

// ---- codec (DBC signals, E2E CRC and alive counter) ----
void BM_Codec_EncodeValveCmd(benchmark::State& st) {
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::protocol::FrameCodec codec(dbc);
  exc::protocol::ValveCmdMsg m;
  m.enable = true;
  m.spool = {0.1, -0.2, 0.3};
  exc::protocol::Frame f;
  for (auto _ : st) {
    benchmark::DoNotOptimize(codec.encode(m, f));
    m.spool[0] += 1e-9;
  }
}
BENCHMARK(BM_Codec_EncodeValveCmd);

void BM_Codec_DecodeEncoder(benchmark::State& st) {
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::protocol::FrameCodec tx(dbc), rx(dbc);
  std::array<exc::protocol::Frame, 15> frames;  // one turn of the alive counter: every one accepted
  for (auto& f : frames) {
    exc::protocol::EncoderMsg e;
    e.position_counts = 70000;
    tx.encode(0, e, f);
  }
  exc::protocol::Decoded out;
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(rx.decode(frames[k], out));
    k = (k + 1) % frames.size();
  }
}
BENCHMARK(BM_Codec_DecodeEncoder);

// ---- one control cycle (observer + law + force loop), and the whole period on the node ----
// t runs from t_from; with t_to > t_from it wraps back there (to stay on one part of a path).
void run_cycle(benchmark::State& st, exc::Observer& obs, exc::Controller& ctl, const exc::Vec3& q0,
               double t_from = 0.0, double t_to = 0.0) {
  static const exc::ExcavatorModel model(params());
  exc::ControlCycle cycle(model, params(), exc::CycleConfig{}, obs, ctl);
  exc::Measurement m;
  m.q = q0;
  m.p_cap = exc::Vec3::Constant(5e6);
  m.p_rod = exc::Vec3::Constant(3e6);
  // The controller's time is counted in periods from the reset (m.cycle); m.t is its clock.
  const auto first = static_cast<std::uint32_t>(std::lround(t_from / 1e-3));
  const auto last = static_cast<std::uint32_t>(std::lround(t_to / 1e-3));
  m.cycle = 0;
  cycle.reset(m);
  m.cycle = first;
  for (auto _ : st) {
    ++m.cycle;
    if (t_to > t_from && m.cycle > last) m.cycle = first;
    m.t = m.cycle * 1e-3;
    benchmark::DoNotOptimize(cycle.step(m));
  }
}

void BM_ControlCycleStep_JointPd(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::Vec3 q0(0.44, -1.31, -0.87);
  exc::JointPdController pd(model, exc::JointPdGains{}, exc::JointReference(q0, q0, 0.0, 1.0));
  exc::DifferenceVelocityEstimator diff(1e-3, 5e-3);
  run_cycle(st, diff, pd, q0);
}
BENCHMARK(BM_ControlCycleStep_JointPd);

// The paper's proposed controller: SMO + TCF/BLF on all three errors, Table 2 gains.
void BM_ControlCycleStep_Proposed(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::LineContour c = case1_line();
  exc::ContouringController ctl(model, c, proposed_config());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  run_cycle(st, smo, ctl, *model.inverse_kinematics(c.at(0.0).r));
}
BENCHMARK(BM_ControlCycleStep_Proposed);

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
  const exc::LineContour c = case1_line();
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

// The contour check, whole (firmware/contouring/contour_check.hpp): Case 1's line (201 samples:
// reference, inverse kinematics, joint ranges) and the trench pass (2001, and J^-1 r_d' each).
// items/s: samples per second.
void contour_check(benchmark::State& st, const exc::Contour& c, std::size_t samples) {
  const exc::ExcavatorModel model(params());
  for (auto _ : st) benchmark::DoNotOptimize(exc::check_contour(model, params().limits, c));
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(samples));
}
void BM_ContourCheck_Line(benchmark::State& st) { contour_check(st, case1_line(), exc::ContourChecker::kLineSamples + 1); }
BENCHMARK(BM_ContourCheck_Line);
void BM_ContourCheck_Path(benchmark::State& st) { contour_check(st, trench_path(), exc::ContourChecker::kPathSamples + 1); }
BENCHMARK(BM_ContourCheck_Path);

// The proposed controller on the trench pass's first corner, moving task frame.
void BM_ControlCycleStep_ProposedOnACorner(benchmark::State& st) {
  const exc::ExcavatorModel model(params());
  const exc::Contour c(trench_path());
  exc::ContouringController ctl(model, c, proposed_config());
  exc::SlidingModeObserver smo(model, exc::table2_smo_config(), 1e-3);
  run_cycle(st, smo, ctl, *model.inverse_kinematics(c.at(4.4).r), 4.4, 5.8);
}
BENCHMARK(BM_ControlCycleStep_ProposedOnACorner);

// The whole period: decode + E2E + estimate + control + force loop + encode (Case 1, proposed).
void BM_WholeCycle(benchmark::State& st) {
  exc::benchmarks::NodeCycleFixture fx;
  for (auto _ : st) benchmark::DoNotOptimize(fx.period());
  if (fx.node().counters().rejected_total != 0) st.SkipWithError("frames were rejected: the fixture is wrong");
  if (!fx.armed()) st.SkipWithError("the supervisor stopped the control: the periods timed are not the control path");
}
BENCHMARK(BM_WholeCycle);

// ---- the plant alone: one 0.1 ms step of MuJoCo + valve and cylinder hydraulics + friction ----
// Real-time factor = 1e-4 s / time per step (BENCHMARKS.md).
void BM_PlantStep_Hydraulic(benchmark::State& st) {
  exc::plant::Plant plant(params(), exc::plant::PlantConfig{});
  plant.set_joint_state({0.44, -1.31, -0.87}, {0.0, 0.0, 0.0});
  plant.balance_pressures_for_rest();
  plant.set_valve_commands({0.05, -0.05, 0.02});
  long n = 0;
  for (auto _ : st) {
    plant.step();
    if (++n % 20000 == 0) {  // stay inside the strokes: back to the start every 2 s
      plant.set_joint_state({0.44, -1.31, -0.87}, {0.0, 0.0, 0.0});
      plant.balance_pressures_for_rest();
      plant.set_valve_commands({0.05, -0.05, 0.02});
    }
  }
  benchmark::DoNotOptimize(plant.q());
}
BENCHMARK(BM_PlantStep_Hydraulic);

}  // namespace

BENCHMARK_MAIN();
