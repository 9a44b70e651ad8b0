#pragma once
// Joint-space PD with model-based gravity compensation, through the cylinders:
//   tau = G(q) + M(q) (qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd_hat)),  u = Ja^-T tau.
// The foundation's stand-in for the paper's controllers; uses the same seam.
#include "controller.hpp"

namespace exc {

struct JointPdGains {
  double natural_frequency = 40.0;  // rad/s
  double damping_ratio = 1.0;
};

class JointPdController final : public Controller {
 public:
  JointPdController(const ExcavatorModel& model, const JointPdGains& gains) noexcept;
  Vec3 desired_force(const ControlInput& in) noexcept override;

 private:
  const ExcavatorModel& model_;
  double kp_, kd_;
};

}  // namespace exc
