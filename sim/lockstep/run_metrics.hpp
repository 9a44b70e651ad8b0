#pragma once
// Run metrics and the per-sample CSV, from what the controller saw (its telemetry) and what the
// machine did (the plant's truth), one pair per controller period. The in-process runner and
// the bus bench feed the same object, so their outputs compare byte for byte.
// Definitions: docs/output_format.md.
#include <array>
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "firmware/app/node_telemetry.hpp"
#include "firmware/node/controller_node.hpp"
#include "plant_sim/plant_node.hpp"
#include "sim/scenario/scenario.hpp"

namespace exc {

// How fast the disturbance estimate followed one tip-wrench step.
struct DisturbanceStepResponse {
  double t = 0;                      // s, time of the step
  std::array<double, 3> jump{};      // rad/s^2, the step of the true d per joint
  // s from the step until d_hat has moved 90 % of the jump, per joint; NaN if not reached
  // before the next step (or the end).
  std::array<double, 3> rise_time_90{};
  // s, the largest rise time among the joints whose jump is at least 10 % of the step's largest
  // (smaller jumps drown in the estimate's noise); NaN if one of them was not reached.
  double worst = 0;
};

// The errors on one piece of the contour (a path's leg or corner; a line is one piece), over
// the samples whose reference point lies on it. The first piece includes the rest before the
// motion, the last the rest after it.
struct PieceMetrics {
  std::string name;                   // "leg 1", "corner 1", ...; "contour" for a line, "run" for joint references
  double t_begin = 0, t_end = 0;      // s, first and last sample on it
  std::uint64_t samples = 0;
  std::array<double, 3> max_abs_eps{};
  std::array<std::uint64_t, 3> bound_violations{};
};

struct RunSummary {
  double simulated_s = 0, wall_s = 0;
  std::uint64_t cycles = 0;
  // Task-frame errors of the true tip (MuJoCo) against the reference, in the contour's own frame
  // (moving along a path, whatever frame the controller uses; T(0) for joint references).
  std::array<double, 3> max_abs_eps{}, rms_eps{}, steady_max_abs_eps{};
  std::array<std::uint64_t, 3> bound_violations{};  // samples with |eps_i| >= b_i(t)
  std::array<double, 3> max_error_ratio{};          // max over samples of |eps_i| / b_i(t): the margin
  std::array<std::uint64_t, 3> barrier_clamped{};   // cycles the controller clamped the barrier term
  double max_tip_error = 0;          // m, |tip - reference| (position) over the run
  double rms_tip_error = 0;          // m
  double steady_max_tip_error = 0;   // m, over the steady window
  double steady_window_start = 0;    // s, the window is [start, end of run]
  std::vector<DisturbanceStepResponse> steps;
  double rms_velocity_estimate_error = 0;  // rad/s, over all samples and joints
  double max_abs_spool = 0;          // normalised
  double max_abs_cylinder_force = 0; // N
  double min_supply_pressure = 0;    // Pa
  std::uint64_t saturated_cycles = 0;
  // Spool activity (the chatter a valve lives with) and force ripple, per joint:
  std::array<double, 3> spool_total_variation_per_s{};  // 1/s, commanded spool, controlled periods
  std::array<double, 3> spool_power_above_20hz{};       // normalised^2, commanded spool, steady window
  double spool_saturated_share = 0;                     // saturated_cycles / controlled periods
  std::array<double, 3> cylinder_force_ripple{};        // N, rms of the part above 20 Hz, steady window
  std::uint64_t refused_cycles = 0;
  bool end_stop_hit = false;
  std::vector<PieceMetrics> pieces;
  // The supervisor: periods not armed (after the first armed one), and the safe state if any.
  std::uint64_t unarmed_cycles = 0;
  bool safe = false;
  double safe_at_s = 0;          // s, the first period in the safe state
  std::uint8_t first_fault = 0;  // 0 none, else Fault + 1 (firmware/supervisor/supervisor.hpp)
  std::uint32_t faults = 0;      // latched at the end of the run
  // Periods whose valves did not follow the controller (not armed, or a fault found): their
  // errors are written to the CSV against the reference, but kept out of every error statistic.
  std::uint64_t uncontrolled_cycles = 0;
};

class RunMetrics {
 public:
  // csv: per-sample rows (header written here), or none.
  RunMetrics(const Scenario& sc, std::ostream* csv);
  ~RunMetrics();
  void add(const ControllerTelemetry& c, const plant::PlantTruth& p);
  RunSummary finish(double period);

 private:
  struct Impl;
  // add's two halves: the error statistics (controlled periods only) and the CSV row (every period).
  static void accumulate_errors(Impl& m, const ControllerTelemetry& c, const plant::PlantTruth& p, double t,
                                const Vec3& eps, double tip_err, const Vec3& bound, PieceMetrics& piece);
  static void write_row(Impl& m, const ControllerTelemetry& c, const plant::PlantTruth& p, double t, const Vec3& eps,
                        const Vec3& r_ref, const Vec3& bound, const Vec3& qd_true, const Vec3& qd_hat,
                        const Vec3& d_hat, const Vec3& d_true, const Vec3& spool);
  std::unique_ptr<Impl> impl_;
};

// The summary as one JSON object, SI units (non-finite values as null: not reached / not defined).
nlohmann::ordered_json summary_json(const Scenario& scenario, const RunSummary& s);
// The summary as a few lines of text for people.
std::string summary_text(const Scenario& scenario, const RunSummary& s);

}  // namespace exc
