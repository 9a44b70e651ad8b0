#pragma once
// One 1 kHz controller period (docs/architecture.md): observer -> reference and control law -> force loop
// -> output checks. Pure: no I/O, no clock, no heap. The same object runs in the lockstep
// runner, on the bench and in replay; its output depends only on the measurements it is given.
#include <cstdint>

#include "firmware/control/controller.hpp"
#include "firmware/model/excavator_model.hpp"
#include "firmware/force_loop/force_loop.hpp"
#include "firmware/observers/observer.hpp"

namespace exc {

struct Measurement {
  double t = 0;          // s, the controller's clock for this period
  std::uint32_t cycle = 0;  // the period's index on the controller's grid (t = cycle x period)
  Vec3 q;                // rad, from the encoders
  Vec3 p_cap, p_rod;     // Pa, chamber pressures
};

// Which cylinder force the observer is told acted over the last period (the u of eq. 2).
enum class ObserverForceInput : std::uint8_t {
  kMeasured,   // p_cap A_cap - p_rod A_rod from this sample's pressures: the force loop's error
               // stays out of d, the force loop alone must track
  kCommanded,  // the desired force sent last period: the force loop's error is part of d and
               // the observer rejects it with the rest
};

struct CycleConfig {
  double period = 1e-3;  // s
  ForceLoopConfig force_loop;
  ObserverForceInput observer_input = ObserverForceInput::kMeasured;
};

struct CycleOutput {
  Vec3 spool;            // normalised spool commands, -1 .. 1 (0 = neutral)
  Vec3 qd_hat;           // rad/s
  Vec3 d_hat;            // rad/s^2
  Vec3 force_desired;    // N
  Vec3 force_measured;   // N, from the chamber pressures (the observer's input)
  ControlOutput control; // reference, task-frame errors, bounds, controller flags
  std::uint32_t flags = 0;
};

class ControlCycle {
 public:
  // model: the node's one model of the machine (the observer's and the controller's), kept by reference.
  ControlCycle(const ExcavatorModel& model, const MachineParams& p, const CycleConfig& cfg, Observer& observer,
               Controller& controller) noexcept;

  // Arms at the first measurement: observer at rest at its pose, controller time 0 at its cycle.
  void reset(const Measurement& first) noexcept;
  CycleOutput step(const Measurement& m) noexcept;

  // s, the controller's time at m: whole periods since the last reset. Counted in periods, not
  // as a difference of clock times, so that a run armed at any cycle sees the same times, to the
  // last bit, as one armed at cycle 0 ((N + k) T - N T is not k T in floating point).
  double time_since_reset(const Measurement& m) const noexcept {
    return static_cast<double>(m.cycle - cycle0_) * cfg_.period;
  }

 private:
  const ExcavatorModel& model_;
  ForceLoop force_loop_;
  CycleConfig cfg_;
  Observer& observer_;
  Controller& controller_;
  Vec3 retracted_length_;  // m, cylinder pin-to-pin length at y = 0 (fixed at start-up)
  Vec3 last_command_ = Vec3::Zero();  // N, the desired force sent last period
  Vec3 force_rate_ = Vec3::Zero();    // N/s, filtered rate of the desired force
  double rate_filter_gain_ = 0.0;     // first-order filter coefficient (fixed at start-up)
  std::uint32_t cycle0_ = 0;  // the cycle of the last reset
};

}  // namespace exc
