#pragma once
// One 1 kHz controller period: estimate -> reference -> control law -> force loop -> checks.
// Pure: no I/O, no clock, no heap. The same object runs in the lockstep runner, on the bench and
// in replay; its output depends only on the measurements it is given.
#include <cstdint>

#include "controller.hpp"
#include "excavator_model.hpp"
#include "force_loop.hpp"
#include "joint_reference.hpp"

namespace exc {

struct Measurement {
  double t = 0;          // s, the controller's time for this period
  Vec3 q;                // rad, from the encoders
  Vec3 p_cap, p_rod;     // Pa, chamber pressures
};

struct CycleConfig {
  double period = 1e-3;                       // s
  double velocity_filter_time_constant = 0.005;  // s, first-order filter on the encoder difference
  ForceLoopConfig force_loop;
};

enum CycleFlags : std::uint32_t {
  kFlagNonFiniteInput = 1u << 0,
  kFlagNonFiniteForce = 1u << 1,
  kFlagSpoolSaturated = 1u << 2,
};

struct CycleOutput {
  Vec3 spool;            // normalised spool commands, -1 .. 1 (0 = neutral)
  Vec3 qd_hat;           // rad/s
  Vec3 d_hat;            // rad/s^2
  Vec3 force_desired;    // N
  Vec3 force_measured;   // N
  Vec3 q_ref;            // rad
  std::uint32_t flags = 0;
};

class ControlCycle {
 public:
  ControlCycle(const MachineParams& p, const CycleConfig& cfg, Controller& controller,
               const JointReference& reference) noexcept;

  // Starts from rest at the first measurement's pose.
  void reset(const Measurement& first) noexcept;
  CycleOutput step(const Measurement& m) noexcept;

  const ExcavatorModel& model() const noexcept { return model_; }
  std::uint64_t cycles() const noexcept { return cycles_; }
  std::uint64_t refused_outputs() const noexcept { return refused_; }

 private:
  ExcavatorModel model_;
  ForceLoop force_loop_;
  CycleConfig cfg_;
  Controller& controller_;
  JointReference reference_;
  Vec3 retracted_length_;  // m, cylinder pin-to-pin length at y = 0 (fixed at start-up)
  Vec3 q_prev_ = Vec3::Zero();
  Vec3 qd_hat_ = Vec3::Zero();
  std::uint64_t cycles_ = 0;
  std::uint64_t refused_ = 0;
};

}  // namespace exc
