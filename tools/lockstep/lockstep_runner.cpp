#include "lockstep_runner.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <sstream>

#include "control_cycle.hpp"
#include "joint_pd_controller.hpp"
#include "plant.hpp"
#include "sensor_scaling.hpp"

namespace exc {

namespace {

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
    "q1_ref_rad,q2_ref_rad,q3_ref_rad,qd1_hat_rad_s,qd2_hat_rad_s,qd3_hat_rad_s,"
    "u1_N,u2_N,u3_N,spool_cmd1,spool_cmd2,spool_cmd3,spool1,spool2,spool3,"
    "p_cap1_Pa,p_cap2_Pa,p_cap3_Pa,p_rod1_Pa,p_rod2_Pa,p_rod3_Pa,p_supply_Pa,"
    "f_cyl1_N,f_cyl2_N,f_cyl3_N,fx_tip_N,fy_tip_N,mz_tip_Nm,d1_rad_s2,d2_rad_s2,d3_rad_s2,flags\n";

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
  cc.velocity_filter_time_constant = sc.velocity_filter;
  const ExcavatorModel model(machine);
  JointPdController controller(model, sc.pd);
  const JointReference reference(sc.q_initial, sc.q_target, sc.move_start, sc.move_time);
  ControlCycle cycle(machine, cc, controller, reference);

  const long steps_per_cycle = std::lround(opt.period / opt.plant_step);
  const auto n_cycles = static_cast<std::uint64_t>(std::llround(sc.duration / opt.period));
  RunSummary s;
  s.min_supply_pressure = plant.supply().pressure();
  double sum_sq = 0.0;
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

    // The state at this sample, the command computed from it.
    const auto tip = plant.tip_pose();
    const Vec3 r_ref = model.forward_kinematics(out.q_ref);
    const double tip_err = std::hypot(tip[0] - r_ref[0], tip[1] - r_ref[1]);
    const auto q = plant.q();
    const double joint_err = (Vec3(q[0], q[1], q[2]) - out.q_ref).cwiseAbs().maxCoeff();
    s.max_tip_error = std::max(s.max_tip_error, tip_err);
    sum_sq += tip_err * tip_err;
    if (t >= sc.duration - sc.settle_window - 1e-12) {
      s.steady_max_tip_error = std::max(s.steady_max_tip_error, tip_err);
      s.steady_max_joint_error = std::max(s.steady_max_joint_error, joint_err);
    }
    s.max_abs_spool = std::max(s.max_abs_spool, out.spool.cwiseAbs().maxCoeff());
    const auto f = plant.hydraulic_forces();
    for (double v : f) s.max_abs_cylinder_force = std::max(s.max_abs_cylinder_force, std::abs(v));
    if (out.flags & kFlagSpoolSaturated) ++s.saturated_cycles;
    s.end_stop_hit = s.end_stop_hit || plant.at_end_stop();

    if (opt.csv) {
      row.clear();
      row.num(t);
      row.num3(q);
      row.num3(plant.qd());
      row.num3(tip);
      row.vec3(r_ref);
      row.vec3(out.q_ref);
      row.vec3(out.qd_hat);
      row.vec3(out.force_desired);
      row.vec3(out.spool);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().spool);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().p_cap);
      for (int i = 0; i < 3; ++i) row.num(plant.channel(i).state().p_rod);
      row.num(plant.supply().pressure());
      row.num3(f);
      const auto w = plant.tip_wrench();
      row.num(w.fx);
      row.num(w.fy);
      row.num(w.mz);
      row.num3(plant.true_disturbance());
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
  s.cycles = n_cycles;
  s.refused_cycles = cycle.refused_outputs();
  s.simulated_s = static_cast<double>(n_cycles) * opt.period;
  s.rms_tip_error = n_cycles ? std::sqrt(sum_sq / static_cast<double>(n_cycles)) : 0.0;
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

std::string summary_json(const Scenario& sc, const RunSummary& s) {
  std::ostringstream o;
  o.precision(10);
  o << "{\"scenario\": \"" << sc.name << "\", \"seed\": " << sc.seed << ", \"simulated_s\": " << s.simulated_s
    << ", \"wall_s\": " << s.wall_s << ", \"cycles\": " << s.cycles << ", \"max_tip_error\": " << s.max_tip_error
    << ", \"rms_tip_error\": " << s.rms_tip_error << ", \"steady_max_tip_error\": " << s.steady_max_tip_error
    << ", \"steady_max_joint_error\": " << s.steady_max_joint_error << ", \"steady_window_s\": " << sc.settle_window
    << ", \"max_abs_spool\": " << s.max_abs_spool << ", \"max_abs_cylinder_force\": " << s.max_abs_cylinder_force
    << ", \"min_supply_pressure\": " << s.min_supply_pressure << ", \"saturated_cycles\": " << s.saturated_cycles
    << ", \"refused_cycles\": " << s.refused_cycles << ", \"end_stop_hit\": " << (s.end_stop_hit ? "true" : "false")
    << "}";
  return o.str();
}

}  // namespace exc
