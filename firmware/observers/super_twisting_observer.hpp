#pragma once
// Second-order super-twisting observer (beyond the paper; docs/controllers.md "Chatter-free
// observers", eq. (O1)-(O3)): Levant's second-order robust exact differentiator, non-recursive
// form, with the model's acceleration as a known input. Per joint, e = x1 - z1:
//   z1' = z2 + k1 L^(1/3) |e|^(2/3) sgn(e)                 (O1)
//   z2' = f(x1, z2) + g(x1) u + z3 + k2 L^(2/3) |e|^(1/3) sgn(e)   (O2)
//   z3' = k3 L sgn(e)                                       (O3)
//   q'_hat = z2,  d_hat = z3
// L bounds |d'| (rad/s^3). The discontinuity sits only in z3's rate, so d_hat is the integral of a
// bounded signal: it moves at most k3 L dt a period, where the Table 2 SMO's d_hat moves by
// omega eta / eps_v times an encoder count. Forward Euler at the controller period, timed as the
// ESO: each call advances over the last period with that period's error, then takes the new error;
// the estimates are the advanced z2, z3 (no direct path from this sample's quantisation).
#include "firmware/model/excavator_model.hpp"
#include "firmware/observers/observer.hpp"

namespace exc {

struct SuperTwistingObserverConfig {
  double disturbance_rate_bound = 2000.0;  // L, rad/s^3
  // Levant's gains for the second-order differentiator (non-recursive form).
  double k1 = 2.0, k2 = 2.12, k3 = 1.1;
  double linear_bandwidth = 300.0;  // w, rad/s: linear terms 3w e, 3w^2 e, w^3 e (0: Levant's alone)
};

// (O1)-(O3)'s injection term: c |e_i|^p sgn(e_i) per joint (0 where e_i = 0).
Vec3 sto_injection(const Vec3& e, double c, double p) noexcept;

class SuperTwistingObserver final : public Observer {
 public:
  SuperTwistingObserver(const ExcavatorModel& model, const SuperTwistingObserverConfig& cfg, double period) noexcept;
  void reset(const Vec3& q) noexcept override;
  StateEstimate update(const Vec3& q, const Vec3& u) noexcept override;

 private:
  const ExcavatorModel& model_;
  double dt_;
  double c1_, c2_, c3_;  // k1 L^(1/3), k2 L^(2/3), k3 L
  double l1_, l2_, l3_;  // 3w, 3w^2, w^3
  Vec3 z1_ = Vec3::Zero(), z2_ = Vec3::Zero(), z3_ = Vec3::Zero();
  Vec3 q_last_ = Vec3::Zero(), e_last_ = Vec3::Zero();
  bool started_ = false;
};

}  // namespace exc
