#pragma once
// A digging sequence from one trench job: the passes a site's planner would send, each a job of
// its own, run one after another with an arm per pass (the operator confirms each). Tool code.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware/app/node_telemetry.hpp"
#include "firmware/control/period_flags.hpp"
#include "firmware/job/job_definition.hpp"
#include "firmware/supervisor/supervisor.hpp"

namespace exc {

// `passes` jobs at growing depth: pass k (1..passes) is `trench` with its bottom raised by
// h = (passes - k) x step_m, so that the last pass is the trench itself; pass k goes to slot k.
// Entry and exit (the first and last waypoints) stay; the walls keep their slopes: the first
// inner waypoint slides up the entry leg by h, the last up the exit leg, any between goes
// straight up (with one inner waypoint, it goes straight up). step_m must be a whole number of
// the bus's steps (10 um). Throws std::invalid_argument otherwise, for a trench that is no path
// of 3 points or more, or for a wall that does not rise by more than h.
inline std::vector<JobDefinition> digging_passes(const JobDefinition& trench, int passes, double step_m) {
  if (trench.kind != JobKind::kPath || trench.point_count < 3)
    throw std::invalid_argument("a digging sequence needs a path job of 3 waypoints or more");
  if (passes < 1 || passes > static_cast<int>(kJobSlots))
    throw std::invalid_argument("passes: 1.." + std::to_string(kJobSlots) + " (one job slot each)");
  std::int32_t step = 0;
  if (!to_job_steps(step_m, kJobPointStepsPerMetre, step) || step <= 0)
    throw std::invalid_argument("the pass depth " + std::to_string(step_m) + " m is not a positive whole number of 10 um steps");
  const std::size_t last = trench.point_count - 1;
  std::vector<JobDefinition> out;
  for (int k = 1; k <= passes; ++k) {
    JobDefinition pass = trench;
    pass.slot = static_cast<std::uint8_t>(k);
    const std::int64_t h = static_cast<std::int64_t>(passes - k) * step;
    // Waypoint i up by h, along the leg to waypoint `outer` (i itself: straight up); in steps.
    const auto raise = [&](std::size_t i, std::size_t outer) {
      const std::int64_t dx = trench.points[2 * outer] - trench.points[2 * i];
      const std::int64_t dy = trench.points[2 * outer + 1] - trench.points[2 * i + 1];
      if (outer != i && dy <= h)
        throw std::invalid_argument("waypoint " + std::to_string(i + 1) + ": its wall rises " + std::to_string(static_cast<double>(dy) / kJobPointStepsPerMetre) +
                                    " m, not more than the pass's " + std::to_string(static_cast<double>(h) / kJobPointStepsPerMetre) + " m");
      const double slide = outer == i ? 0.0 : static_cast<double>(dx) * static_cast<double>(h) / static_cast<double>(dy);
      pass.points[2 * i] = static_cast<std::int32_t>(trench.points[2 * i] + std::llround(slide));
      pass.points[2 * i + 1] = static_cast<std::int32_t>(trench.points[2 * i + 1] + h);
    };
    for (std::size_t i = 1; i < last; ++i) raise(i, last == 2 ? i : i == 1 ? 0 : i + 1 == last ? last : i);
    out.push_back(pass);
  }
  return out;
}

// One pass of a digging run, from the controller's telemetry: the periods armed on the contour
// (from the arm, or from the end of the approach move before it, to the next approach or the end).
struct PassMetrics {
  double start_s = 0, duration_s = 0;   // s, controller time
  double deepest_reference_m = 0;        // the lowest y of the reference (the pass's bottom)
  std::array<double, 3> max_error_ratio{};  // max |eps_i| / b_i
  std::uint64_t bound_violations = 0;       // periods x channels with |eps_i| >= b_i
};

// The passes of a run: armed periods split at the approach moves (kFlagApproach) between them
// (and at a disarm); `period` the controller's (s).
inline std::vector<PassMetrics> digging_pass_metrics(const std::vector<ControllerTelemetry>& tl, double period) {
  std::vector<PassMetrics> out;
  bool in_pass = false;
  for (const ControllerTelemetry& c : tl) {
    const bool contour = c.mode == static_cast<std::uint8_t>(SupervisorMode::kArmed) && !(c.flags & kFlagApproach);
    if (!contour) {
      in_pass = false;
      continue;
    }
    if (!in_pass) {
      out.push_back(PassMetrics{c.t, 0, c.r_ref[1], {}, 0});
      in_pass = true;
    }
    PassMetrics& p = out.back();
    p.duration_s += period;
    p.deepest_reference_m = std::min(p.deepest_reference_m, c.r_ref[1]);
    for (std::size_t i = 0; i < 3; ++i) {
      p.max_error_ratio[i] = std::max(p.max_error_ratio[i], std::abs(c.eps[i]) / c.bound[i]);
      p.bound_violations += std::abs(c.eps[i]) >= c.bound[i];
    }
  }
  return out;
}

}  // namespace exc
