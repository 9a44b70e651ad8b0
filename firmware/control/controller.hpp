#pragma once
// The seam between the cycle and a control law (ros2_control style: read -> update -> write).
// A controller turns the estimated state and the reference into desired cylinder forces u;
// the cycle owns estimation, the force loop and the output checks. No heap, no I/O.
#include "excavator_model.hpp"
#include "types.hpp"

namespace exc {

struct ControlInput {
  double t = 0;       // s since start of the run
  Vec3 q;             // rad, measured
  Vec3 qd_hat;        // rad/s, estimated
  Vec3 d_hat;         // rad/s^2, estimated lumped disturbance (zero where no observer runs)
  Vec3 q_ref;         // rad, joint reference (joint-space controllers)
  Vec3 qd_ref, qdd_ref;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual void reset() noexcept {}
  // Desired cylinder forces u (N).
  virtual Vec3 desired_force(const ControlInput& in) noexcept = 0;
};

}  // namespace exc
