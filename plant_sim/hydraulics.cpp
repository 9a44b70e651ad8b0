#include "plant_sim/hydraulics.hpp"

#include <algorithm>
#include <cmath>

namespace exc::plant {

HydraulicChannel::HydraulicChannel(const CylinderParams& c, const MachineParams& m, const PlantTruth& t)
    : area_cap_(c.area_cap()),
      area_rod_(c.area_rod()),
      stroke_(c.stroke),
      dead_cap_(c.dead_volume_cap * t.dead_volume_factor),
      dead_rod_(c.dead_volume_rod * t.dead_volume_factor),
      kv_(m.valve.kv() * t.valve_flow_factor),
      dead_band_(t.valve_dead_band),
      tau_(m.valve.spool_time_constant),
      dp_lam_(m.valve.laminar_transition),
      leakage_(m.valve.leakage),
      beta_(m.supply.bulk_modulus * t.bulk_modulus_factor),
      p_tank_(m.supply.tank_pressure),
      p_port_relief_(m.supply.port_relief_pressure),
      k_port_relief_(m.valve.rated_flow / m.supply.port_relief_override),
      p_cav_(m.supply.cavitation_pressure),
      f_coulomb_(c.coulomb_friction * t.friction_factor),
      f_viscous_(c.viscous_friction * t.friction_factor),
      f_stribeck_(c.stribeck_extra * t.friction_factor),
      v_stribeck_(c.stribeck_velocity),
      v_smooth_(c.coulomb_smoothing) {
  s_.p_cap = s_.p_rod = p_tank_;
}

double HydraulicChannel::orifice_flow(double x_abs, double dp) const {
  // kv x dp / (dp^2 + dp_lam^2)^(1/4): sqrt(|dp|) sign(dp) above dp_lam, linear below it.
  return kv_ * x_abs * dp / std::sqrt(std::sqrt(dp * dp + dp_lam_ * dp_lam_));
}

double HydraulicChannel::chamber_volume_cap(double y) const {
  return dead_cap_ + area_cap_ * std::clamp(y, 0.0, stroke_);
}
double HydraulicChannel::chamber_volume_rod(double y) const {
  return dead_rod_ + area_rod_ * (stroke_ - std::clamp(y, 0.0, stroke_));
}

double HydraulicChannel::opening(double spool) const {
  if (dead_band_ <= 0.0) return spool;
  return std::copysign(std::max(std::abs(spool) - dead_band_, 0.0) / (1.0 - dead_band_), spool);
}

std::array<double, 2> HydraulicChannel::pressure_rates(double y, double yd, double p_supply) const {
  const double x = opening(s_.spool), p1 = s_.p_cap, p2 = s_.p_rod;
  double q1, q2;  // flows into the cap and rod chambers through the valve
  if (x >= 0.0) {
    q1 = orifice_flow(x, p_supply - p1);
    q2 = orifice_flow(x, p_tank_ - p2);
  } else {
    q1 = orifice_flow(-x, p_tank_ - p1);
    q2 = orifice_flow(-x, p_supply - p2);
  }
  const double q_leak = leakage_ * (p1 - p2);
  const double q_relief1 = k_port_relief_ * std::max(0.0, p1 - p_port_relief_);
  const double q_relief2 = k_port_relief_ * std::max(0.0, p2 - p_port_relief_);
  return {beta_ / chamber_volume_cap(y) * (q1 - area_cap_ * yd - q_leak - q_relief1),
          beta_ / chamber_volume_rod(y) * (q2 + area_rod_ * yd + q_leak - q_relief2)};
}

double HydraulicChannel::step(double dt, double spool_command, double y, double yd, double p_supply) {
  const double x = s_.spool, open = opening(x);
  const double drawn =
      open >= 0.0 ? orifice_flow(open, p_supply - s_.p_cap) : orifice_flow(-open, p_supply - s_.p_rod);
  const auto rates = pressure_rates(y, yd, p_supply);
  s_.p_cap = std::max(p_cav_, s_.p_cap + dt * rates[0]);
  s_.p_rod = std::max(p_cav_, s_.p_rod + dt * rates[1]);
  // First-order spool, exact discretisation; command and travel saturate at +-1.
  const double cmd = std::clamp(std::isfinite(spool_command) ? spool_command : 0.0, -1.0, 1.0);
  s_.spool = std::clamp(cmd + (x - cmd) * std::exp(-dt / tau_), -1.0, 1.0);
  return drawn;
}

double HydraulicChannel::friction_force(double yd) const {
  const double s = yd / v_stribeck_;
  return (f_coulomb_ + f_stribeck_ * std::exp(-s * s)) * std::tanh(yd / v_smooth_) + f_viscous_ * yd;
}

HydraulicSupply::HydraulicSupply(const MachineParams& m, const PlantTruth& t)
    : q_pump_(m.supply.pump_flow),
      p_relief_(m.supply.relief_pressure * t.supply_pressure_factor),
      k_relief_(m.supply.pump_flow / m.supply.relief_override),
      volume_(m.supply.line_volume),
      beta_(m.supply.bulk_modulus * t.bulk_modulus_factor),
      p_tank_(m.supply.tank_pressure),
      p_(equilibrium_pressure()) {}

double HydraulicSupply::relief_flow() const { return k_relief_ * std::max(0.0, p_ - p_relief_); }

double HydraulicSupply::equilibrium_pressure() const { return p_relief_ + q_pump_ / k_relief_; }

void HydraulicSupply::step(double dt, double flow_drawn) {
  p_ = std::max(p_tank_, p_ + dt * beta_ / volume_ * (q_pump_ - flow_drawn - relief_flow()));
}

}  // namespace exc::plant
