#pragma once
// In-process lockstep simulation: the firmware cycle at 1 ms, the plant at 0.1 ms, commands held
// between controller steps. Deterministic: the same machine file, scenario and seed give the
// same output bytes. Output format and metric definitions: docs/output_format.md.
#include <array>
#include <cstdint>
#include <functional>
#include <ostream>
#include <vector>

#include "control_cycle.hpp"
#include "machine_params.hpp"
#include "scenario.hpp"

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

struct RunSummary {
  double simulated_s = 0, wall_s = 0;
  std::uint64_t cycles = 0;
  // Task-frame errors of the true tip (MuJoCo) against the reference, in the controller's frame.
  std::array<double, 3> max_abs_eps{}, rms_eps{}, steady_max_abs_eps{};
  std::array<std::uint64_t, 3> bound_violations{};  // samples with |eps_i| >= b_i(t)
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
  std::uint64_t refused_cycles = 0;
  bool end_stop_hit = false;
};

// One controller sample as the runner saw it (for tests and tools that need more than the CSV).
struct Sample {
  Measurement m;      // what the firmware was given
  CycleOutput out;    // what it answered
  Vec3 qd_true, d_true;
};

struct RunOptions {
  double period = 1e-3;              // s, controller
  double plant_step = 1e-4;          // s
  std::ostream* csv = nullptr;       // per-sample output, or none
  // Called once per simulated second with the simulated time (progress reports).
  std::function<void(double)> progress;
  std::function<void(const Sample&)> on_sample;  // every controller sample, or none
};

RunSummary run_lockstep(const MachineParams& machine, const Scenario& scenario, const RunOptions& opt);

// The summary as one JSON object, SI units.
std::string summary_json(const Scenario& scenario, const RunSummary& s);

}  // namespace exc
