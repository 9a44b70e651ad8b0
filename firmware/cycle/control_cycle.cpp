#include "control_cycle.hpp"

#include <cmath>

namespace exc {

namespace {
bool finite(const Vec3& v) { return v.allFinite(); }
}  // namespace

ControlCycle::ControlCycle(const MachineParams& p, const CycleConfig& cfg, Controller& controller,
                           const JointReference& reference) noexcept
    : model_(p), force_loop_(p, cfg.force_loop), cfg_(cfg), controller_(controller), reference_(reference) {
  for (int i = 0; i < 3; ++i) retracted_length_[i] = model_.cylinder(i).retracted_length;
}

void ControlCycle::reset(const Measurement& first) noexcept {
  q_prev_ = first.q;
  qd_hat_.setZero();
  cycles_ = 0;
  refused_ = 0;
  controller_.reset();
}

CycleOutput ControlCycle::step(const Measurement& m) noexcept {
  CycleOutput out;
  out.spool.setZero();
  out.qd_hat = qd_hat_;
  out.d_hat.setZero();
  out.force_desired.setZero();
  out.force_measured.setZero();
  out.q_ref = m.q;
  ++cycles_;
  if (!finite(m.q) || !finite(m.p_cap) || !finite(m.p_rod) || !std::isfinite(m.t)) {
    out.flags |= kFlagNonFiniteInput;  // neutral spools, state untouched
    ++refused_;
    return out;
  }

  // Velocity: filtered backward difference of the encoder angles (no observer in this stage).
  const double a = cfg_.period / (cfg_.velocity_filter_time_constant + cfg_.period);
  qd_hat_ += a * ((m.q - q_prev_) / cfg_.period - qd_hat_);
  q_prev_ = m.q;
  out.qd_hat = qd_hat_;

  const JointReferenceSample ref = reference_.at(m.t);
  out.q_ref = ref.q;
  ControlInput in;
  in.t = m.t;
  in.q = m.q;
  in.qd_hat = qd_hat_;
  in.d_hat.setZero();
  in.q_ref = ref.q;
  in.qd_ref = ref.qd;
  in.qdd_ref = ref.qdd;
  const Vec3 u = controller_.desired_force(in);
  out.force_measured = force_loop_.measured_force(m.p_cap, m.p_rod);
  if (!finite(u)) {
    out.flags |= kFlagNonFiniteForce;
    ++refused_;
    return out;
  }
  out.force_desired = u;

  const Vec3 y = model_.cylinder_lengths(m.q) - retracted_length_;
  const Vec3 yd = model_.actuator_jacobian(m.q) * qd_hat_;
  out.spool = force_loop_.spool_command(u, Vec3::Zero(), m.p_cap, m.p_rod, y, yd);
  if (!finite(out.spool)) {
    out.spool.setZero();
    out.flags |= kFlagNonFiniteForce;
    ++refused_;
  } else if (out.spool.cwiseAbs().maxCoeff() >= 1.0) {
    out.flags |= kFlagSpoolSaturated;
  }
  return out;
}

}  // namespace exc
