#include "joint_pd_controller.hpp"

#include <Eigen/LU>

namespace exc {

JointPdController::JointPdController(const ExcavatorModel& model, const JointPdGains& g) noexcept
    : model_(model),
      kp_(g.natural_frequency * g.natural_frequency),
      kd_(2.0 * g.damping_ratio * g.natural_frequency) {}

Vec3 JointPdController::desired_force(const ControlInput& in) noexcept {
  const Vec3 acc = in.qdd_ref + kp_ * (in.q_ref - in.q) + kd_ * (in.qd_ref - in.qd_hat);
  const Vec3 tau = model_.gravity(in.q) + model_.mass_matrix(in.q) * acc;
  const Mat3 ja = model_.actuator_jacobian(in.q);  // diagonal
  return tau.cwiseQuotient(ja.diagonal());
}

}  // namespace exc
