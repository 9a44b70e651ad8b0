#include "firmware/observers/sliding_mode_observer.hpp"

#include <cmath>

namespace exc {

Vec3 smo_switching_function(const Vec3& e, double eta, double eps_v, bool per_joint_norm) noexcept {
  Vec3 v = Vec3::Zero();
  if (per_joint_norm) {
    for (int i = 0; i < 3; ++i) {
      const double den = std::abs(e[i]) + eps_v;
      if (e[i] != 0.0) v[i] = eta * e[i] / den;
    }
    return v;
  }
  const double n = e.norm();
  if (n == 0.0) return v;  // eq. 5: v = 0 where x1 = s1
  return (eta / (n + eps_v)) * e;
}

void SlidingModeObserver::reset(const Vec3& q) noexcept {
  s1_ = q;
  s2_.setZero();
  v_filtered_.setZero();
  adaptive_.reset();
  started_ = false;
}

StateEstimate SlidingModeObserver::update(const Vec3& q, const Vec3& u) noexcept {
  if (started_) {  // eq. 4 over the last period
    const Vec3 s2_rate = model_.joint_acceleration(q_last_, s2_, u) + cfg_.omega * v_last_;
    s1_ += dt_ * (s2_ + v_last_);
    s2_ += dt_ * s2_rate;
  }
  started_ = true;
  const Vec3 v = smo_switching_function(q - s1_, cfg_.eta, cfg_.eps_v, cfg_.per_joint_norm);
  q_last_ = q;
  v_last_ = v;
  if (cfg_.adaptive.on()) {  // (O5)
    const Vec3 d_hat = adaptive_.step(cfg_.omega * v);
    return {s2_ + d_hat / cfg_.omega, d_hat};
  }
  if (cfg_.output_filter > 0.0) {  // (O4)
    v_filtered_ += dt_ / (cfg_.output_filter + dt_) * (v - v_filtered_);
    return {s2_ + v_filtered_, cfg_.omega * v_filtered_};
  }
  return {s2_ + v, cfg_.omega * v};  // eq. 12
}

}  // namespace exc
