#pragma once
// Sliding mode observer, paper eq. 4 (observer), 5 / 13 (switching function) and 12 (estimates):
//   s1' = s2 + v
//   s2' = f(x1, s2) + g(x1) u + omega v
//   q'_hat = s2 + v,   d_hat = omega v
// Discretised at the controller period with forward Euler. Each call first advances the state
// over the last period with that period's v_{k-1}, x1_{k-1} and the force u that acted over it,
// then computes v_k from the new error; v_k gives this sample's estimates and drives the next
// advance (docs/equations.md, eq. (12): recomputing v after the update makes the sampled loop unstable).
#include "firmware/model/excavator_model.hpp"
#include "firmware/observers/adaptive_low_pass.hpp"
#include "firmware/observers/observer.hpp"

namespace exc {

struct SlidingModeObserverConfig {
  double omega = 200.0;  // 1/s, Table 2
  double eta = 150.0;    // rad/s, Table 2
  double eps_v = 0.3;    // rad, Table 2 (eq. 13); 0 gives the discontinuous eq. 5
  // false: v from the Euclidean norm of the 3-vector error (the paper's form, default);
  // true: each joint with its own |e_i| (documented variant).
  bool per_joint_norm = false;
  // > 0: the filtered variant (docs/controllers.md, eq. (O4)): eq. 12 with v through a first-order
  // low-pass of this time constant (s); 0: eq. 12 as written.
  double output_filter = 0.0;
  // On: the adaptive variant (docs/controllers.md, eq. (O5)): eq. 12's d_hat = omega v through
  // the adaptive low-pass, q'_hat = s2 + d_hat / omega with the same filtered v. It takes the
  // place of output_filter.
  AdaptiveLowPassConfig adaptive;
};

// Eq. 13 (eq. 5 when eps_v = 0): v = eta e / (||e|| + eps_v), and 0 where e = 0.
Vec3 smo_switching_function(const Vec3& e, double eta, double eps_v, bool per_joint_norm) noexcept;

class SlidingModeObserver final : public Observer {
 public:
  SlidingModeObserver(const ExcavatorModel& model, const SlidingModeObserverConfig& cfg, double period) noexcept
      : model_(model), cfg_(cfg), dt_(period), adaptive_(cfg.adaptive, period) {}
  void reset(const Vec3& q) noexcept override;
  StateEstimate update(const Vec3& q, const Vec3& u) noexcept override;

 private:
  const ExcavatorModel& model_;
  SlidingModeObserverConfig cfg_;
  double dt_;
  Vec3 s1_ = Vec3::Zero(), s2_ = Vec3::Zero();
  Vec3 q_last_ = Vec3::Zero(), v_last_ = Vec3::Zero();  // x1 and v at the last sample
  Vec3 v_filtered_ = Vec3::Zero();
  AdaptiveLowPass3 adaptive_;
  bool started_ = false;
};

}  // namespace exc
