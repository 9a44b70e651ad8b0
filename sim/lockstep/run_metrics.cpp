#include "sim/lockstep/run_metrics.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "firmware/cycle/control_cycle.hpp"
#include "firmware/supervisor/supervisor.hpp"
#include "sim/lockstep/csv_writer.hpp"
#include "sim/lockstep/signal_activity.hpp"

namespace exc {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kActivityCutoffHz = 20.0;  // above it a spool's or force's motion is chatter, not tracking

Vec3 to_vec(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }
std::array<double, 3> to_array(const Vec3& v) { return {v[0], v[1], v[2]}; }

// What one CSV row is made of.
struct RowInputs {
  const ControllerTelemetry& c;
  const plant::PlantTruth& p;
  double t;
  const Vec3 &eps, &r_ref, &bound, &qd_true, &qd_hat, &d_hat, &d_true, &spool;
};
// The per-sample CSV, one entry per group of columns: its names (one per value; the unused
// ones null) and its values. The header and every row come from this table alone.
struct CsvColumns {
  std::array<const char*, 3> names;
  std::array<double, 3> (*values)(const RowInputs&);
  bool integer = false;  // written as an unsigned integer
};
using R = RowInputs;
const std::array<CsvColumns, 21> kCsvColumns = {{
    {{"t_s"}, [](const R& r) { return std::array<double, 3>{r.t}; }},
    {{"q1_rad", "q2_rad", "q3_rad"}, [](const R& r) { return r.p.q; }},
    {{"qd1_rad_s", "qd2_rad_s", "qd3_rad_s"}, [](const R& r) { return to_array(r.qd_true); }},
    {{"x_m", "y_m", "phi_rad"}, [](const R& r) { return r.p.tip; }},
    {{"x_ref_m", "y_ref_m", "phi_ref_rad"}, [](const R& r) { return to_array(r.r_ref); }},
    {{"eps_n_m", "eps_t_m", "eps_phi_rad"}, [](const R& r) { return to_array(r.eps); }},
    {{"b_n_m", "b_t_m", "b_phi_rad"}, [](const R& r) { return to_array(r.bound); }},
    {{"eps_n_meas_m", "eps_t_meas_m", "eps_phi_meas_rad"}, [](const R& r) { return r.c.eps; }},
    {{"qd1_hat_rad_s", "qd2_hat_rad_s", "qd3_hat_rad_s"}, [](const R& r) { return to_array(r.qd_hat); }},
    {{"d1_hat_rad_s2", "d2_hat_rad_s2", "d3_hat_rad_s2"}, [](const R& r) { return to_array(r.d_hat); }},
    {{"d1_rad_s2", "d2_rad_s2", "d3_rad_s2"}, [](const R& r) { return to_array(r.d_true); }},
    {{"u1_N", "u2_N", "u3_N"}, [](const R& r) { return r.c.force_desired; }},
    {{"f_meas1_N", "f_meas2_N", "f_meas3_N"}, [](const R& r) { return r.c.force_measured; }},
    {{"f_cyl1_N", "f_cyl2_N", "f_cyl3_N"}, [](const R& r) { return r.p.f_cyl; }},
    {{"spool_cmd1", "spool_cmd2", "spool_cmd3"}, [](const R& r) { return to_array(r.spool); }},
    {{"spool1", "spool2", "spool3"}, [](const R& r) { return r.p.spool; }},
    {{"p_cap1_Pa", "p_cap2_Pa", "p_cap3_Pa"}, [](const R& r) { return r.p.p_cap; }},
    {{"p_rod1_Pa", "p_rod2_Pa", "p_rod3_Pa"}, [](const R& r) { return r.p.p_rod; }},
    {{"p_supply_Pa"}, [](const R& r) { return std::array<double, 3>{r.p.p_supply}; }},
    {{"fx_tip_N", "fy_tip_N", "mz_tip_Nm"}, [](const R& r) { return r.p.wrench; }},
    // The flag word (a 32-bit integer, exact in a double).
    {{"flags"}, [](const R& r) { return std::array<double, 3>{static_cast<double>(r.c.flags)}; }, true},
}};

std::string csv_header() {
  std::string h;
  for (const CsvColumns& col : kCsvColumns)
    for (const char* name : col.names)
      if (name != nullptr) (h += h.empty() ? "" : ",") += name;
  return h + '\n';
}

// Which of the CSV's values are written as integers, one entry per column.
std::vector<bool> csv_integer_columns() {
  std::vector<bool> integer;
  for (const CsvColumns& col : kCsvColumns)
    for (const char* name : col.names)
      if (name != nullptr) integer.push_back(col.integer);
  return integer;
}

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

struct RunMetrics::Impl {
  const Scenario& sc;
  std::ostream* csv;
  RunSummary s;
  std::array<double, 3> sum_sq_eps{};
  double sum_sq_tip = 0.0, sum_sq_qd = 0.0;
  std::uint64_t n = 0, n_controlled = 0;
  bool was_armed = false;
  StepTracker tracker;
  std::size_t next_step = 0;
  std::unique_ptr<CsvWriter> writer;  // with a CSV
  std::vector<double> row;            // one row's values, reused
  // Per joint: the commanded spool of the controlled periods, and in the steady window the
  // commanded spool and the cylinder force (for the activity metrics, computed at the end).
  std::array<std::vector<double>, 3> spool_run, spool_steady, force_steady;
};

RunMetrics::RunMetrics(const Scenario& sc, std::ostream* csv)
    : impl_(std::make_unique<Impl>(Impl{sc, csv, {}, {}, 0.0, 0.0, 0, 0, false, {}, 0, {}, {}, {}, {}, {}})) {
  impl_->s.steady_window_start = sc.duration - sc.settle_window;
  impl_->s.min_supply_pressure = std::numeric_limits<double>::infinity();
  auto& pieces = impl_->s.pieces;
  if (sc.controller.reference == ReferenceKind::kPathContour) {
    for (std::size_t i = 0; i < sc.controller.contour.pieces(); ++i)
      pieces.push_back(PieceMetrics{(i % 2 ? "corner " : "leg ") + std::to_string(i / 2 + 1), 0, 0, 0, {}, {}});
  } else {
    pieces.push_back(PieceMetrics{sc.controller.follows_contour() ? "contour" : "run", 0, 0, 0, {}, {}});
  }
  if (csv) {
    *csv << csv_header();
    impl_->writer = std::make_unique<CsvWriter>(*csv, csv_integer_columns());
    impl_->row.reserve(impl_->writer->columns());
  }
}

RunMetrics::~RunMetrics() = default;  // the writer writes the rows it still holds

void RunMetrics::add(const ControllerTelemetry& c, const plant::PlantTruth& p) {
  Impl& m = *impl_;
  RunSummary& s = m.s;
  const double t = c.t;
  const Vec3 r_ref = to_vec(c.r_ref);
  // The contour's own frame at t (moving along a path), whatever frame the controller uses;
  // eq. 15's T(0) for joint references.
  const ContourSample where = m.sc.controller.follows_contour() ? m.sc.controller.contour.at(t) : ContourSample{};
  const Mat3 T = task_transform(where.theta);
  const Vec3 eps = T * (r_ref - to_vec(p.tip));
  PieceMetrics& piece = s.pieces[std::min<std::size_t>(where.piece, s.pieces.size() - 1)];
  if (piece.samples++ == 0) piece.t_begin = t;
  piece.t_end = t;
  const Vec3 d_true = to_vec(p.d_true);
  const Vec3 qd_true = to_vec(p.qd);
  const Vec3 bound = to_vec(c.bound);
  const Vec3 qd_hat = to_vec(c.qd_hat);
  const Vec3 d_hat = to_vec(c.d_hat);
  const Vec3 spool = to_vec(c.spool);
  if (c.mode == static_cast<std::uint8_t>(SupervisorMode::kArmed)) m.was_armed = true;
  else if (m.was_armed) ++s.unarmed_cycles;
  if (c.mode == static_cast<std::uint8_t>(SupervisorMode::kSafe) && !s.safe) {
    s.safe = true;
    s.safe_at_s = t;
  }
  if (c.mode == static_cast<std::uint8_t>(SupervisorMode::kSafe) && !s.first_fault && c.faults)
    s.first_fault = static_cast<std::uint8_t>(std::countr_zero(c.faults) + 1);
  s.faults = c.faults;
  const double tip_err = std::hypot(p.tip[0] - r_ref[0], p.tip[1] - r_ref[1]);
  if (!c.controlled) ++s.uncontrolled_cycles;
  if (c.controlled) accumulate_errors(m, c, p, t, eps, tip_err, bound, piece);
  write_row(m, c, p, t, eps, r_ref, bound, qd_true, qd_hat, d_hat, d_true, spool);
  ++m.n;
}

void RunMetrics::accumulate_errors(Impl& m, const ControllerTelemetry& c, const plant::PlantTruth& p, double t,
                                   const Vec3& eps, double tip_err, const Vec3& bound, PieceMetrics& piece) {
  RunSummary& s = m.s;
  ++m.n_controlled;
  const Vec3 qd_true = to_vec(p.qd);
  const Vec3 qd_hat = to_vec(c.qd_hat);
  const Vec3 spool = to_vec(c.spool);
  s.max_tip_error = std::max(s.max_tip_error, tip_err);
  m.sum_sq_tip += tip_err * tip_err;
  const bool steady = t >= s.steady_window_start - 1e-12;
  if (steady) s.steady_max_tip_error = std::max(s.steady_max_tip_error, tip_err);
  for (std::size_t i = 0; i < 3; ++i) {
    const double e = std::abs(eps[static_cast<Eigen::Index>(i)]);
    s.max_abs_eps[i] = std::max(s.max_abs_eps[i], e);
    m.sum_sq_eps[i] += e * e;
    if (steady) s.steady_max_abs_eps[i] = std::max(s.steady_max_abs_eps[i], e);
    piece.max_abs_eps[i] = std::max(piece.max_abs_eps[i], e);
    if (!(e < bound[static_cast<Eigen::Index>(i)])) ++s.bound_violations[i], ++piece.bound_violations[i];
    if (const double b = bound[static_cast<Eigen::Index>(i)]; b > 0) s.max_error_ratio[i] = std::max(s.max_error_ratio[i], e / b);
    if (c.flags & (kFlagBarrierClampedN << i)) ++s.barrier_clamped[i];
  }
  m.sum_sq_qd += (qd_hat - qd_true).squaredNorm();
  s.max_abs_spool = std::max(s.max_abs_spool, spool.cwiseAbs().maxCoeff());
  for (double v : p.f_cyl) s.max_abs_cylinder_force = std::max(s.max_abs_cylinder_force, std::abs(v));
  if (c.flags & kFlagSpoolSaturated) ++s.saturated_cycles;
  for (std::size_t j = 0; j < 3; ++j) {
    m.spool_run[j].push_back(c.spool[j]);
    if (!steady) continue;
    m.spool_steady[j].push_back(c.spool[j]);
    m.force_steady[j].push_back(p.f_cyl[j]);
  }
  if (c.flags & (kFlagNonFiniteInput | kFlagNonFiniteForce)) ++s.refused_cycles;
  s.end_stop_hit = s.end_stop_hit || p.end_stop;
  s.min_supply_pressure = std::min(s.min_supply_pressure, p.p_supply_min);

  // Disturbance steps: this sample is the last before the wrench changes (the plant applies
  // the new wrench from t onwards), the next one carries the jump.
  const auto& dist = m.sc.disturbance;
  const Vec3 d_true = to_vec(p.d_true);
  const Vec3 d_hat = to_vec(c.d_hat);
  if (m.tracker.active()) m.tracker.sample(t, d_true, d_hat);
  if (m.next_step < dist.size() && dist[m.next_step].t <= t + 1e-9) {
    if (m.tracker.active()) s.steps.push_back(m.tracker.finish());
    if (dist[m.next_step].t > 0.0) m.tracker.begin(t, d_true, d_hat);
    ++m.next_step;
  }
}

void RunMetrics::write_row(Impl& m, const ControllerTelemetry& c, const plant::PlantTruth& p, double t,
                           const Vec3& eps, const Vec3& r_ref, const Vec3& bound, const Vec3& qd_true,
                           const Vec3& qd_hat, const Vec3& d_hat, const Vec3& d_true, const Vec3& spool) {
  if (m.writer) {
    m.row.clear();
    const RowInputs in{c, p, t, eps, r_ref, bound, qd_true, qd_hat, d_hat, d_true, spool};
    for (const CsvColumns& col : kCsvColumns) {
      const std::array<double, 3> v = col.values(in);
      for (std::size_t i = 0; i < v.size() && col.names[i] != nullptr; ++i) m.row.push_back(v[i]);
    }
    m.writer->add(m.row);
  }
}

RunSummary RunMetrics::finish(double period) {
  Impl& m = *impl_;
  RunSummary& s = m.s;
  if (m.writer) m.writer->finish();
  if (m.tracker.active()) s.steps.push_back(m.tracker.finish());
  s.cycles = m.n;
  s.simulated_s = static_cast<double>(m.n) * period;
  const double n = m.n_controlled ? static_cast<double>(m.n_controlled) : 1.0;
  s.rms_tip_error = std::sqrt(m.sum_sq_tip / n);
  for (std::size_t i = 0; i < 3; ++i) s.rms_eps[i] = std::sqrt(m.sum_sq_eps[i] / n);
  s.rms_velocity_estimate_error = std::sqrt(m.sum_sq_qd / (3.0 * n));
  s.spool_saturated_share = static_cast<double>(s.saturated_cycles) / n;
  for (std::size_t j = 0; j < 3; ++j) {
    s.spool_total_variation_per_s[j] = total_variation_per_s(m.spool_run[j], period);
    s.spool_power_above_20hz[j] = power_above(m.spool_steady[j], period, kActivityCutoffHz);
    s.cylinder_force_ripple[j] = std::sqrt(power_above(m.force_steady[j], period, kActivityCutoffHz));
  }
  if (!std::isfinite(s.min_supply_pressure)) s.min_supply_pressure = 0.0;
  return s;
}

namespace {
// JSON has no NaN or infinity: null = not reached / not defined.
nlohmann::ordered_json num(double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; }
template <class T>
nlohmann::ordered_json nums(const T& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const auto& x : v) a.push_back(num(static_cast<double>(x)));
  return a;
}
template <class T>
nlohmann::ordered_json counts(const T& v) {
  return nlohmann::ordered_json(std::vector<std::uint64_t>(v.begin(), v.end()));
}
}  // namespace

nlohmann::ordered_json summary_json(const Scenario& sc, const RunSummary& s) {
  nlohmann::ordered_json j;
  j["scenario"] = sc.name;
  j["controller"] = controller_kind_name(sc.controller.kind);
  j["seed"] = sc.seed;
  j["simulated_s"] = num(s.simulated_s);
  j["wall_s"] = num(s.wall_s);
  j["cycles"] = s.cycles;
  j["max_abs_eps_n"] = num(s.max_abs_eps[0]);
  j["max_abs_eps_t"] = num(s.max_abs_eps[1]);
  j["max_abs_eps_phi"] = num(s.max_abs_eps[2]);
  j["rms_eps_n"] = num(s.rms_eps[0]);
  j["rms_eps_t"] = num(s.rms_eps[1]);
  j["rms_eps_phi"] = num(s.rms_eps[2]);
  j["steady_max_abs_eps_n"] = num(s.steady_max_abs_eps[0]);
  j["steady_max_abs_eps_t"] = num(s.steady_max_abs_eps[1]);
  j["steady_max_abs_eps_phi"] = num(s.steady_max_abs_eps[2]);
  j["steady_window_s"] = nums(std::array<double, 2>{s.steady_window_start, s.simulated_s});
  j["bound_violations_n"] = s.bound_violations[0];
  j["bound_violations_t"] = s.bound_violations[1];
  j["bound_violations_phi"] = s.bound_violations[2];
  j["max_error_ratio"] = nums(s.max_error_ratio);
  j["barrier_clamped_cycles"] = counts(s.barrier_clamped);
  std::vector<double> worst, step_t;
  nlohmann::ordered_json per = nlohmann::ordered_json::array();
  for (const DisturbanceStepResponse& st : s.steps) {
    worst.push_back(st.worst);
    step_t.push_back(st.t);
    per.push_back({{"t_s", num(st.t)}, {"jump_rad_s2", nums(st.jump)}, {"rise_time_90_s", nums(st.rise_time_90)}});
  }
  j["d_hat_rise_time_90"] = nums(worst);
  j["d_hat_step_times_s"] = nums(step_t);
  j["d_hat_steps"] = per;
  j["rms_velocity_estimate_error"] = num(s.rms_velocity_estimate_error);
  j["max_abs_cylinder_force"] = num(s.max_abs_cylinder_force);
  j["max_abs_spool"] = num(s.max_abs_spool);
  j["max_tip_error"] = num(s.max_tip_error);
  j["rms_tip_error"] = num(s.rms_tip_error);
  j["steady_max_tip_error"] = num(s.steady_max_tip_error);
  j["min_supply_pressure"] = num(s.min_supply_pressure);
  j["saturated_cycles"] = s.saturated_cycles;
  j["spool_total_variation_per_s"] = nums(s.spool_total_variation_per_s);
  j["spool_power_above_20hz"] = nums(s.spool_power_above_20hz);
  j["spool_saturated_share"] = num(s.spool_saturated_share);
  j["cylinder_force_ripple"] = nums(s.cylinder_force_ripple);
  j["refused_cycles"] = s.refused_cycles;
  j["end_stop_hit"] = s.end_stop_hit;
  j["task_frame"] = sc.controller.task_frame == TaskFrameMode::kMoving ? "moving" : "switched";
  j["observer"] = std::string(observer_choice_name(sc.controller.observer));
  nlohmann::ordered_json pieces = nlohmann::ordered_json::array();
  for (const PieceMetrics& p : s.pieces)
    pieces.push_back({{"name", p.name},
                      {"t_s", nums(std::array<double, 2>{p.t_begin, p.t_end})},
                      {"samples", p.samples},
                      {"max_abs_eps", nums(p.max_abs_eps)},
                      {"bound_violations", counts(p.bound_violations)}});
  j["pieces"] = pieces;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < kFaultCount; ++i)
    if (s.faults & (1u << i)) names.push_back(fault_name(static_cast<Fault>(i)));
  j["supervisor"] = {{"safe", s.safe},
                     {"safe_at_s", num(s.safe ? s.safe_at_s : 0.0)},
                     {"first_fault", s.first_fault ? fault_name(static_cast<Fault>(s.first_fault - 1)) : "none"},
                     {"faults", names},
                     {"unarmed_cycles", s.unarmed_cycles},
                     {"uncontrolled_cycles", s.uncontrolled_cycles}};
  return j;
}

}  // namespace exc

namespace exc {

std::string summary_text(const Scenario& sc, const RunSummary& s) {
  std::ostringstream o;
  o << "run " << sc.name << " (controller " << controller_kind_name(sc.controller.kind) << ", seed " << sc.seed << "): " << s.simulated_s
    << " s simulated in " << s.wall_s << " s wall (" << s.simulated_s / s.wall_s << "x real time)\n"
    << "  tip error vs reference: max " << s.max_tip_error * 1e3 << " mm, rms " << s.rms_tip_error * 1e3
    << " mm, steady window (" << s.steady_window_start << " s to end) max " << s.steady_max_tip_error * 1e3
    << " mm\n";
  if (s.safe) {
    o << "  SUPERVISOR: safe state from t = " << s.safe_at_s << " s, first fault "
      << (s.first_fault ? fault_name(static_cast<Fault>(s.first_fault - 1)) : "?") << " (valves neutral from then on; "
      << s.unarmed_cycles << " periods not armed)\n";
  }
  if (sc.controller.contouring()) {
    static const char* ch[3] = {"n", "t", "phi"};
    for (std::size_t i = 0; i < 3; ++i) {
      const double k = i == 2 ? 1.0 : 1e3;  // mm for n and t, rad for phi
      o << "  eps_" << ch[i] << ": max " << s.max_abs_eps[i] * k << ", rms " << s.rms_eps[i] * k << ", steady max "
        << s.steady_max_abs_eps[i] * k << (i == 2 ? " rad" : " mm") << "; bound violations " << s.bound_violations[i]
        << " samples\n";
    }
    if (s.pieces.size() > 1) {
      for (const PieceMetrics& p : s.pieces)
        o << "    " << p.name << " (" << p.t_begin << "-" << p.t_end << " s): max |eps| " << p.max_abs_eps[0] * 1e3
          << " / " << p.max_abs_eps[1] * 1e3 << " mm / " << p.max_abs_eps[2] << " rad, violations "
          << p.bound_violations[0] << "/" << p.bound_violations[1] << "/" << p.bound_violations[2] << "\n";
    }
    o << "  d_hat 90 % rise per step (worst joint):";
    for (const auto& st : s.steps) o << " " << st.t << " s: " << st.worst * 1e3 << " ms;";
    o << "\n  velocity estimate rms error " << s.rms_velocity_estimate_error << " rad/s\n";
  }
  o << "  max |spool| " << s.max_abs_spool << " (saturated in " << s.saturated_cycles << " cycles), max |cylinder force| "
    << s.max_abs_cylinder_force << " N, min supply " << s.min_supply_pressure / 1e6 << " MPa\n"
    << "  spool travel per s " << s.spool_total_variation_per_s[0] << " / " << s.spool_total_variation_per_s[1] << " / "
    << s.spool_total_variation_per_s[2] << ", power above 20 Hz " << s.spool_power_above_20hz[0] << " / "
    << s.spool_power_above_20hz[1] << " / " << s.spool_power_above_20hz[2] << ", force ripple "
    << s.cylinder_force_ripple[0] << " / " << s.cylinder_force_ripple[1] << " / " << s.cylinder_force_ripple[2]
    << " N (boom / arm / bucket)\n"
    << "  end stop hit: " << (s.end_stop_hit ? "yes" : "no") << ", refused cycles: " << s.refused_cycles << "\n";
  return o.str();
}

}  // namespace exc
