#include "firmware/cycle/control_cycle.hpp"

#include <cmath>

namespace exc {

namespace {
ForceLoopConfig with_period(ForceLoopConfig f, double period) {
  f.period = period;
  return f;
}
}  // namespace

ControlCycle::ControlCycle(const ExcavatorModel& model, const MachineParams& p, const CycleConfig& cfg,
                           Observer& observer, Controller& controller) noexcept
    : model_(model), force_loop_(p, with_period(cfg.force_loop, cfg.period)), cfg_(cfg), observer_(observer), controller_(controller) {
  for (int i = 0; i < 3; ++i) retracted_length_[i] = model_.cylinder(i).retracted_length;
  rate_filter_gain_ = cfg.period / (cfg.force_loop.rate_filter_time_constant + cfg.period);
}

void ControlCycle::reset(const Measurement& first) noexcept {
  cycle0_ = first.cycle;
  observer_.reset(first.q);
  force_loop_.reset();
  force_rate_.setZero();
  last_command_ = force_loop_.measured_force(first.p_cap, first.p_rod);
  controller_.reset();
}

CycleOutput ControlCycle::step(const Measurement& m) noexcept {
  CycleOutput out;
  out.spool.setZero();
  out.qd_hat.setZero();
  out.d_hat.setZero();
  out.force_desired.setZero();
  out.force_measured.setZero();
  if (!m.q.allFinite() || !m.p_cap.allFinite() || !m.p_rod.allFinite() || !std::isfinite(m.t)) {
    out.flags |= kFlagNonFiniteInput;  // neutral spools, state untouched
    return out;
  }

  out.force_measured = force_loop_.measured_force(m.p_cap, m.p_rod);
  const StateEstimate est = observer_.update(
      m.q, cfg_.observer_input == ObserverForceInput::kMeasured ? out.force_measured : last_command_);
  out.qd_hat = est.qd_hat;
  out.d_hat = est.d_hat;

  ControlInput in;
  in.t = time_since_reset(m);
  in.q = m.q;
  in.qd_hat = est.qd_hat;
  in.d_hat = est.d_hat;
  out.control = controller_.update(in);
  out.flags |= out.control.flags;
  const Vec3& u = out.control.u;
  if (!u.allFinite() || !est.qd_hat.allFinite() || !est.d_hat.allFinite()) {
    out.flags |= kFlagNonFiniteForce;
    return out;
  }
  out.force_desired = u;

  const Vec3 y = model_.cylinder_lengths(m.q) - retracted_length_;
  const Vec3 yd = model_.actuator_jacobian(m.q) * est.qd_hat;
  force_rate_ += rate_filter_gain_ * ((u - last_command_) / cfg_.period - force_rate_);
  last_command_ = u;
  out.spool = force_loop_.spool_command(u, cfg_.force_loop.rate_feedforward * force_rate_, m.p_cap, m.p_rod, y, yd);
  if (!out.spool.allFinite()) {
    out.spool.setZero();
    out.flags |= kFlagNonFiniteForce;
  } else if (out.spool.cwiseAbs().maxCoeff() >= 1.0) {
    out.flags |= kFlagSpoolSaturated;
  }
  return out;
}

}  // namespace exc
