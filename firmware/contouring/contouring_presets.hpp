#pragma once
// The three controllers of Section 5.2 with the gains of Table 2. The bounds are ours.
//   ESOC:     ESO observer, barrier law on eps_n, PD on eps_t and eps_phi
//   SMOC:     SMO observer, the same laws as ESOC
//   proposed: SMO observer, barrier law on all three errors
#include <array>

#include "firmware/contouring/contouring_controller.hpp"
#include "firmware/observers/extended_state_observer.hpp"
#include "firmware/observers/sliding_mode_observer.hpp"

namespace exc {

enum class ContouringPreset : std::uint8_t { kProposed, kSmoc, kEsoc };
enum class ObserverKind : std::uint8_t { kSlidingMode, kExtendedState };

inline ObserverKind preset_observer(ContouringPreset p) noexcept {
  return p == ContouringPreset::kEsoc ? ObserverKind::kExtendedState : ObserverKind::kSlidingMode;
}

// Table 2. k1 = k2 = 100 on every barrier channel; beta_n = beta_t = 0.1, beta_phi = 0.2;
// PD kd_t = 50, kp_t = 200, kd_phi = 100, kp_phi = 500.
inline ContouringConfig table2_contouring_config(ContouringPreset p, const std::array<BoundFunction, 3>& bounds,
                                                 double barrier_weight) noexcept {
  ContouringConfig c;
  c.barrier = {BarrierGains{100.0, 100.0, 0.1}, BarrierGains{100.0, 100.0, 0.1}, BarrierGains{100.0, 100.0, 0.2}};
  c.pd = {PdGains{0.0, 0.0}, PdGains{200.0, 50.0}, PdGains{500.0, 100.0}};
  const ChannelLaw side = p == ContouringPreset::kProposed ? ChannelLaw::kBarrier : ChannelLaw::kPd;
  c.law = {ChannelLaw::kBarrier, side, side};
  c.bound = bounds;
  c.barrier_weight = barrier_weight;
  return c;
}

// Table 2: omega = 200, eta = 150, eps_v = 0.3 (SMO); omega = 200 (ESO).
inline SlidingModeObserverConfig table2_smo_config() noexcept { return {200.0, 150.0, 0.3, false, 0.0, {}}; }
inline ExtendedStateObserverConfig table2_eso_config() noexcept { return {200.0}; }

// Table 2's SMO with continuous outputs (docs/controllers.md, eq. (O4)); not the paper's.
inline SlidingModeObserverConfig filtered_smo_config(double output_filter) noexcept {
  SlidingModeObserverConfig c = table2_smo_config();
  c.output_filter = output_filter;
  return c;
}
// Table 2's SMO with its estimates through the adaptive low-pass (docs/controllers.md, eq. (O5));
// not the paper's.
inline SlidingModeObserverConfig adaptive_smo_config(const AdaptiveLowPassConfig& filter) noexcept {
  SlidingModeObserverConfig c = table2_smo_config();
  c.adaptive = filter;
  return c;
}

}  // namespace exc
