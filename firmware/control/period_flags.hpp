#pragma once
// The flag word of one controller period (telemetry, CTRL_STATUS, the run CSV): one table for
// every layer that sets a bit, so no two layers can claim the same one.
#include <cstdint>

namespace exc {

enum PeriodFlags : std::uint32_t {
  // The cycle (firmware/cycle/control_cycle.hpp)
  kFlagNonFiniteInput = 1u << 0,     // a measurement or estimate not finite: no output
  kFlagNonFiniteForce = 1u << 1,     // the desired force not finite: no output
  kFlagSpoolSaturated = 1u << 2,     // a spool command clipped to +-1
  // The control law (firmware/control/controller.hpp)
  kFlagBarrierClampedN = 1u << 8,    // |eps_n| reached (1 - delta) b_n: barrier term clamped
  kFlagBarrierClampedT = 1u << 9,
  kFlagBarrierClampedPhi = 1u << 10,
  kFlagSingularJacobian = 1u << 11,  // |det J| too small to invert: no output
  // The node (firmware/node/controller_node.hpp)
  kFlagPredictedInput = 1u << 16,    // a period without every sensor answer: missing joints predicted
  kFlagNotControlled = 1u << 17,     // the valves did not follow the cycle (not armed, or a fault found)
  kFlagApproach = 1u << 18,          // the approach move to the contour's start (joint space, before the contour)
};

}  // namespace exc
