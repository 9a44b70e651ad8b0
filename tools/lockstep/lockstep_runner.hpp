#pragma once
// In-process lockstep simulation: the firmware cycle at 1 ms, the plant at 0.1 ms, commands held
// between controller steps. Deterministic: the same machine file, scenario and seed give the
// same output bytes. Output format: docs/output_format.md.
#include <cstdint>
#include <functional>
#include <ostream>

#include "machine_params.hpp"
#include "scenario.hpp"

namespace exc {

struct RunSummary {
  double simulated_s = 0, wall_s = 0;
  std::uint64_t cycles = 0;
  double max_tip_error = 0;          // m, |tip - FK(q_ref)| over the run
  double rms_tip_error = 0;          // m
  double steady_max_tip_error = 0;   // m, over the last settle_window seconds
  double steady_max_joint_error = 0; // rad
  double max_abs_spool = 0;          // normalised
  double max_abs_cylinder_force = 0; // N
  double min_supply_pressure = 0;    // Pa
  std::uint64_t saturated_cycles = 0;
  std::uint64_t refused_cycles = 0;
  bool end_stop_hit = false;
};

struct RunOptions {
  double period = 1e-3;              // s, controller
  double plant_step = 1e-4;          // s
  std::ostream* csv = nullptr;       // per-sample output, or none
  // Called once per simulated second with the simulated time (progress reports).
  std::function<void(double)> progress;
};

RunSummary run_lockstep(const MachineParams& machine, const Scenario& scenario, const RunOptions& opt);

// The summary as one JSON object, SI units.
std::string summary_json(const Scenario& scenario, const RunSummary& s);

}  // namespace exc
