#include "lockstep_runner.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "contouring_presets.hpp"
#include "control_cycle.hpp"
#include "joint_pd_controller.hpp"
#include "plant.hpp"
#include "sensor_scaling.hpp"

namespace exc {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Shortest text that reads back to the same double: exact and byte-for-byte reproducible.
class CsvRow {
 public:
  void num(double v) {
    sep();
    char buf[32];
    auto res = std::to_chars(buf, buf + sizeof buf, v);
    line_.append(buf, res.ptr);
  }
  void num3(const std::array<double, 3>& a) {
    for (double v : a) num(v);
  }
  void vec3(const Vec3& v) {
    for (int i = 0; i < 3; ++i) num(v[i]);
  }
  void integer(std::uint64_t v) {
    sep();
    line_ += std::to_string(v);
  }
  std::string& finish() {
    line_ += '\n';
    return line_;
  }
  void clear() {
    line_.clear();
    first_ = true;
  }

 private:
  void sep() {
    if (!first_) line_ += ',';
    first_ = false;
  }
  std::string line_;
  bool first_ = true;
};

const char* kCsvHeader =
    "t_s,q1_rad,q2_rad,q3_rad,qd1_rad_s,qd2_rad_s,qd3_rad_s,x_m,y_m,phi_rad,x_ref_m,y_ref_m,phi_ref_rad,"
    "eps_n_m,eps_t_m,eps_phi_rad,b_n_m,b_t_m,b_phi_rad,eps_n_meas_m,eps_t_meas_m,eps_phi_meas_rad,"
    "qd1_hat_rad_s,qd2_hat_rad_s,qd3_hat_rad_s,d1_hat_rad_s2,d2_hat_rad_s2,d3_hat_rad_s2,"
    "d1_rad_s2,d2_rad_s2,d3_rad_s2,u1_N,u2_N,u3_N,f_meas1_N,f_meas2_N,f_meas3_N,f_cyl1_N,f_cyl2_N,f_cyl3_N,"
    "spool_cmd1,spool_cmd2,spool_cmd3,spool1,spool2,spool3,"
    "p_cap1_Pa,p_cap2_Pa,p_cap3_Pa,p_rod1_Pa,p_rod2_Pa,p_rod3_Pa,p_supply_Pa,"
    "fx_tip_N,fy_tip_N,mz_tip_Nm,flags\n";

Vec3 to_vec(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }

// Follows one wrench step: the jump of the true d and when d_hat has covered 90 % of it.
class StepTracker {
 public:
  void begin(double t, const Vec3& d_true_before, const Vec3& d_hat_before) {
    r_ = DisturbanceStepResponse{};
    r_.t = t;
    d_before_ = d_true_before;
    d_hat_before_ = d_hat_before;
    first_ = true;
    active_ = true;
  }
  bool active() const { return active_; }
  void sample(double t, const Vec3& d_true, const Vec3& d_hat) {
    if (first_) {  // the first sample after the step carries the jump
      first_ = false;
      const Vec3 jump = d_true - d_before_;
      const double largest = jump.cwiseAbs().maxCoeff();
      for (std::size_t j = 0; j < 3; ++j) {
        r_.jump[j] = jump[static_cast<Eigen::Index>(j)];
        judged_[j] = largest > 0.0 && std::abs(r_.jump[j]) >= 0.1 * largest;
        r_.rise_time_90[j] = kNaN;
      }
    }
    for (std::size_t j = 0; j < 3; ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      if (r_.jump[j] == 0.0 || !std::isnan(r_.rise_time_90[j])) continue;
      if ((d_hat[jj] - d_hat_before_[jj]) / r_.jump[j] >= 0.9) r_.rise_time_90[j] = t - r_.t;
    }
  }
  DisturbanceStepResponse finish() {
    active_ = false;
    r_.worst = 0.0;
    for (std::size_t j = 0; j < 3; ++j) {
      if (!judged_[j]) continue;
      if (std::isnan(r_.rise_time_90[j])) {
        r_.worst = kNaN;
        break;
      }
      r_.worst = std::max(r_.worst, r_.rise_time_90[j]);
    }
    return r_;
  }

 private:
  DisturbanceStepResponse r_;
  Vec3 d_before_, d_hat_before_;
  std::array<bool, 3> judged_{};
  bool first_ = false, active_ = false;
};

}  // namespace

RunSummary run_lockstep(const MachineParams& machine, const Scenario& sc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  plant::PlantConfig pc;
  pc.mjcf.timestep = opt.plant_step;
  pc.seed = sc.seed;
  plant::Plant plant(machine, pc);
  plant.set_joint_state({sc.q_initial[0], sc.q_initial[1], sc.q_initial[2]}, {0, 0, 0});
  plant.balance_pressures_for_rest();

  CycleConfig cc;
  cc.period = opt.period;
  cc.force_loop = sc.force_loop;
  cc.observer_input = sc.observer_input;
  const ExcavatorModel model(machine);

  // Every candidate lives on the stack; the scenario picks one observer and one controller.
  DifferenceVelocityEstimator difference(opt.period, sc.velocity_filter);
  SlidingModeObserver smo(model, table2_smo_config(), opt.period);
  ExtendedStateObserver eso(model, table2_eso_config(), opt.period);
  JointPdController joint_pd(model, sc.pd, JointReference(sc.q_initial, sc.q_target, sc.move_start, sc.move_time));
  const auto preset = preset_from_name(sc.controller);
  ContouringConfig ccfg =
      table2_contouring_config(preset.value_or(ContouringPreset::kProposed), sc.bounds, sc.barrier_weight);
  ccfg.barrier_clamp_fraction = sc.barrier_clamp_fraction;
  ContouringController contouring(model, sc.contour, ccfg);
  Observer* observer = &difference;
  Controller* controller = &joint_pd;
  if (preset) {
    observer = preset_observer(*preset) == ObserverKind::kSlidingMode ? static_cast<Observer*>(&smo) : &eso;
    controller = &contouring;
  }
  ControlCycle cycle(machine, cc, *observer, *controller);
  const Mat3 T = controller->task_transform();

  const long steps_per_cycle = std::lround(opt.period / opt.plant_step);
  const auto n_cycles = static_cast<std::uint64_t>(std::llround(sc.duration / opt.period));
  RunSummary s;
  s.min_supply_pressure = plant.supply().pressure();
  s.steady_window_start = sc.duration - sc.settle_window;
  std::array<double, 3> sum_sq_eps{};
  double sum_sq_tip = 0.0, sum_sq_qd = 0.0;
  StepTracker tracker;
  std::size_t next_step = 0;
  CsvRow row;
  if (opt.csv) *opt.csv << kCsvHeader;

  auto measure = [&](double t) {
    const plant::SensorReadout r = plant.read_sensors();
    Measurement m;
    m.t = t;
    for (int i = 0; i < 3; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      m.q[i] = encoder_counts_to_rad(r.encoder_counts[ui], machine.sensors);
      m.p_cap[i] = pressure_counts_to_pa(r.p_cap_counts[ui], machine.sensors);
      m.p_rod[i] = pressure_counts_to_pa(r.p_rod_counts[ui], machine.sensors);
    }
    return m;
  };

  for (std::uint64_t k = 0; k < n_cycles; ++k) {
    const double t = static_cast<double>(k) * opt.period;
    const Measurement m = measure(t);
    if (k == 0) cycle.reset(m);
    const CycleOutput out = cycle.step(m);
    plant.set_valve_commands({out.spool[0], out.spool[1], out.spool[2]});

    // The true state at this sample, the command computed from it.
    const auto tip = plant.tip_pose();
    const Vec3 r_ref = out.control.r_ref;
    const Vec3 eps = T * (r_ref - to_vec(tip));
    const Vec3 d_true = to_vec(plant.true_disturbance());
    const Vec3 qd_true = to_vec(plant.qd());
    const double tip_err = std::hypot(tip[0] - r_ref[0], tip[1] - r_ref[1]);
    s.max_tip_error = std::max(s.max_tip_error, tip_err);
    sum_sq_tip += tip_err * tip_err;
    const bool steady = t >= s.steady_window_start - 1e-12;
    if (steady) s.steady_max_tip_error = std::max(s.steady_max_tip_error, tip_err);
    for (std::size_t i = 0; i < 3; ++i) {
      const double e = std::abs(eps[static_cast<Eigen::Index>(i)]);
      s.max_abs_eps[i] = std::max(s.max_abs_eps[i], e);
      sum_sq_eps[i] += e * e;
      if (steady) s.steady_max_abs_eps[i] = std::max(s.steady_max_abs_eps[i], e);
      if (!(e < out.control.bound[static_cast<Eigen::Index>(i)])) ++s.bound_violations[i];
      if (out.flags & (kFlagBarrierClampedN << i)) ++s.barrier_clamped[i];
    }
    sum_sq_qd += (out.qd_hat - qd_true).squaredNorm();
    s.max_abs_spool = std::max(s.max_abs_spool, out.spool.cwiseAbs().maxCoeff());
    const auto f = plant.hydraulic_forces();
    for (double v : f) s.max_abs_cylinder_force = std::max(s.max_abs_cylinder_force, std::abs(v));
    if (out.flags & kFlagSpoolSaturated) ++s.saturated_cycles;
    s.end_stop_hit = s.end_stop_hit || plant.at_end_stop();

    if (opt.on_sample) opt.on_sample(Sample{m, out, qd_true, d_true});

    // Disturbance steps: this sample is the last before the wrench changes (the plant applies
    // the new wrench from t onwards), the next one carries the jump.
    if (tracker.active()) tracker.sample(t, d_true, out.d_hat);
    if (next_step < sc.disturbance.size() && sc.disturbance[next_step].t <= t + 1e-9) {
      if (tracker.active()) s.steps.push_back(tracker.finish());
      if (sc.disturbance[next_step].t > 0.0) tracker.begin(t, d_true, out.d_hat);
      ++next_step;
    }

    if (opt.csv) {
      row.clear();
      row.num(t);
      row.num3(plant.q());
      row.vec3(qd_true);
      row.num3(tip);
      row.vec3(r_ref);
      row.vec3(eps);
      row.vec3(out.control.bound);
      row.vec3(out.control.eps);
      row.vec3(out.qd_hat);
      row.vec3(out.d_hat);
      row.vec3(d_true);
      row.vec3(out.force_desired);
      row.vec3(out.force_measured);
      row.num3(f);
      row.vec3(out.spool);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().spool);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().p_cap);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().p_rod);
      row.num(plant.supply().pressure());
      const auto w = plant.tip_wrench();
      row.num(w.fx);
      row.num(w.fy);
      row.num(w.mz);
      row.integer(out.flags);
      *opt.csv << row.finish();
    }

    for (long j = 0; j < steps_per_cycle; ++j) {
      const DisturbanceStep w = sc.wrench_at(plant.time() + 1e-9);
      plant.set_tip_wrench({w.fx, w.fy, w.mz});
      plant.step();
      s.min_supply_pressure = std::min(s.min_supply_pressure, plant.supply().pressure());
    }
    if (opt.progress && (k + 1) % 1000 == 0) opt.progress(static_cast<double>(k + 1) * opt.period);
  }
  if (tracker.active()) s.steps.push_back(tracker.finish());
  s.cycles = n_cycles;
  s.refused_cycles = cycle.refused_outputs();
  s.simulated_s = static_cast<double>(n_cycles) * opt.period;
  const double n = n_cycles ? static_cast<double>(n_cycles) : 1.0;
  s.rms_tip_error = std::sqrt(sum_sq_tip / n);
  for (std::size_t i = 0; i < 3; ++i) s.rms_eps[i] = std::sqrt(sum_sq_eps[i] / n);
  s.rms_velocity_estimate_error = std::sqrt(sum_sq_qd / (3.0 * n));
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

namespace {

class Json {
 public:
  Json() { o_.precision(10); }
  Json& key(const char* k) {
    o_ << (first_ ? "{" : ", ") << '"' << k << "\": ";
    first_ = false;
    return *this;
  }
  Json& num(double v) {
    if (std::isfinite(v))
      o_ << v;
    else
      o_ << "null";  // JSON has no NaN or infinity: null = not reached / not defined
    return *this;
  }
  Json& num(std::uint64_t v) {
    o_ << v;
    return *this;
  }
  Json& str(const std::string& v) {
    o_ << '"' << v << '"';
    return *this;
  }
  Json& boolean(bool v) {
    o_ << (v ? "true" : "false");
    return *this;
  }
  template <class T>
  Json& list(const T& v) {
    o_ << '[';
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (i) o_ << ", ";
      num(v[i]);
    }
    o_ << ']';
    return *this;
  }
  Json& raw(const std::string& s) {
    o_ << s;
    return *this;
  }
  std::string done() { return o_.str() + "}"; }

 private:
  std::ostringstream o_;
  bool first_ = true;
};

}  // namespace

std::string summary_json(const Scenario& sc, const RunSummary& s) {
  Json j;
  j.key("scenario").str(sc.name).key("controller").str(sc.controller).key("seed").num(sc.seed);
  j.key("simulated_s").num(s.simulated_s).key("wall_s").num(s.wall_s).key("cycles").num(s.cycles);
  j.key("max_abs_eps_n").num(s.max_abs_eps[0]).key("max_abs_eps_t").num(s.max_abs_eps[1]);
  j.key("max_abs_eps_phi").num(s.max_abs_eps[2]);
  j.key("rms_eps_n").num(s.rms_eps[0]).key("rms_eps_t").num(s.rms_eps[1]).key("rms_eps_phi").num(s.rms_eps[2]);
  j.key("steady_max_abs_eps_n").num(s.steady_max_abs_eps[0]).key("steady_max_abs_eps_t").num(s.steady_max_abs_eps[1]);
  j.key("steady_max_abs_eps_phi").num(s.steady_max_abs_eps[2]);
  j.key("steady_window_s").list(std::array<double, 2>{s.steady_window_start, s.simulated_s});
  j.key("bound_violations_n").num(s.bound_violations[0]).key("bound_violations_t").num(s.bound_violations[1]);
  j.key("bound_violations_phi").num(s.bound_violations[2]);
  j.key("barrier_clamped_cycles").list(s.barrier_clamped);
  std::vector<double> worst, step_t;
  std::ostringstream per;
  per.precision(10);
  per << '[';
  for (std::size_t i = 0; i < s.steps.size(); ++i) {
    worst.push_back(s.steps[i].worst);
    step_t.push_back(s.steps[i].t);
    Json e;
    e.key("t_s").num(s.steps[i].t).key("jump_rad_s2").list(s.steps[i].jump);
    e.key("rise_time_90_s").list(s.steps[i].rise_time_90);
    per << (i ? ", " : "") << e.done();
  }
  per << ']';
  j.key("d_hat_rise_time_90").list(worst).key("d_hat_step_times_s").list(step_t);
  j.key("d_hat_steps").raw(per.str());
  j.key("rms_velocity_estimate_error").num(s.rms_velocity_estimate_error);
  j.key("max_abs_cylinder_force").num(s.max_abs_cylinder_force).key("max_abs_spool").num(s.max_abs_spool);
  j.key("max_tip_error").num(s.max_tip_error).key("rms_tip_error").num(s.rms_tip_error);
  j.key("steady_max_tip_error").num(s.steady_max_tip_error);
  j.key("min_supply_pressure").num(s.min_supply_pressure).key("saturated_cycles").num(s.saturated_cycles);
  j.key("refused_cycles").num(s.refused_cycles).key("end_stop_hit").boolean(s.end_stop_hit);
  return j.done();
}

}  // namespace exc
