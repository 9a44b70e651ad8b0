#pragma once
// Joint-space PD with model-based gravity compensation, through the cylinders:
//   tau = G(q) + M(q) (qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd_hat)),  u = Ja^-T tau.
// The foundation's stand-in; no bounds. Its errors are reported in the frame of a horizontal
// line (eps_n = e_y, eps_t = e_x).
#include "firmware/control/controller.hpp"
#include "firmware/control/joint_reference.hpp"

namespace exc {

struct JointPdGains {
  double natural_frequency = 40.0;  // rad/s
  double damping_ratio = 1.0;
};

class JointPdController final : public Controller {
 public:
  JointPdController(const ExcavatorModel& model, const JointPdGains& gains, const JointReference& reference) noexcept;
  ControlOutput update(const ControlInput& in) noexcept override;
  void set_reference(const JointReference& reference) noexcept { reference_ = reference; }
  Mat3 task_transform() const noexcept;

 private:
  const ExcavatorModel& model_;
  JointReference reference_;
  double kp_, kd_;
};

}  // namespace exc
