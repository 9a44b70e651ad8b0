#include "firmware/observers/super_twisting_observer.hpp"

#include <cmath>

namespace exc {

Vec3 sto_injection(const Vec3& e, double c, double p) noexcept {
  Vec3 v = Vec3::Zero();
  for (int i = 0; i < 3; ++i)
    if (e[i] != 0.0) v[i] = std::copysign(c * std::pow(std::abs(e[i]), p), e[i]);
  return v;
}

SuperTwistingObserver::SuperTwistingObserver(const ExcavatorModel& model, const SuperTwistingObserverConfig& cfg,
                                             double period) noexcept
    : model_(model),
      dt_(period),
      c1_(cfg.k1 * std::cbrt(cfg.disturbance_rate_bound)),
      c2_(cfg.k2 * std::pow(cfg.disturbance_rate_bound, 2.0 / 3.0)),
      c3_(cfg.k3 * cfg.disturbance_rate_bound),
      l1_(3.0 * cfg.linear_bandwidth),
      l2_(3.0 * cfg.linear_bandwidth * cfg.linear_bandwidth),
      l3_(cfg.linear_bandwidth * cfg.linear_bandwidth * cfg.linear_bandwidth) {}

void SuperTwistingObserver::reset(const Vec3& q) noexcept {
  z1_ = q;
  z2_.setZero();
  z3_.setZero();
  started_ = false;
}

StateEstimate SuperTwistingObserver::update(const Vec3& q, const Vec3& u) noexcept {
  if (started_) {
    const Vec3& e = e_last_;
    const Vec3 z1_rate = z2_ + sto_injection(e, c1_, 2.0 / 3.0) + l1_ * e;                                    // (O1)
    const Vec3 z2_rate = model_.joint_acceleration(q_last_, z2_, u) + z3_ + sto_injection(e, c2_, 1.0 / 3.0) + l2_ * e;  // (O2)
    const Vec3 z3_rate = sto_injection(e, c3_, 0.0) + l3_ * e;                                               // (O3)
    z1_ += dt_ * z1_rate;
    z2_ += dt_ * z2_rate;
    z3_ += dt_ * z3_rate;
  }
  started_ = true;
  q_last_ = q;
  e_last_ = q - z1_;
  return {z2_, z3_};
}

}  // namespace exc
