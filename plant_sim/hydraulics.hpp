#pragma once
// Valve-controlled differential cylinders fed by a fixed pump with a main relief valve.
// Per channel: proportional 4/3 valve (critically lapped) with first-order spool dynamics and
// saturation, orifice flow Q = Kv x sqrt(dp) regularised to laminar flow near dp = 0, chamber
// pressure dynamics p' = beta / V(y) (Q -/+ A y' - Q_leak - Q_port_relief) with dead volumes,
// port (secondary) reliefs, cavitation floor, and Coulomb + viscous + Stribeck friction.
// Independent of MuJoCo and of the firmware: driven by cylinder extension and rate.
#include <array>

#include "machine_params/machine_params.hpp"

namespace exc::plant {

struct CylinderHydraulicState {
  double spool = 0;      // normalised, -1 .. 1
  double p_cap = 0;      // Pa
  double p_rod = 0;      // Pa
};

class HydraulicChannel {
 public:
  HydraulicChannel(const CylinderParams& c, const MachineParams& m, const PlantTruth& truth);

  // Advances spool and chamber pressures by dt with the cylinder at extension y (m, from fully
  // retracted) moving at y' (m/s). Returns the flow drawn from the supply line (m^3/s).
  double step(double dt, double spool_command, double y, double yd, double p_supply);
  // Chamber-pressure derivatives (Pa/s) at the present state: exposed for tests.
  std::array<double, 2> pressure_rates(double y, double yd, double p_supply) const;

  double hydraulic_force() const { return s_.p_cap * area_cap_ - s_.p_rod * area_rod_; }
  double friction_force(double yd) const;
  const CylinderHydraulicState& state() const { return s_; }
  void set_state(const CylinderHydraulicState& s) { s_ = s; }
  double area_cap() const { return area_cap_; }
  double area_rod() const { return area_rod_; }
  double chamber_volume_cap(double y) const;
  double chamber_volume_rod(double y) const;
  // Flow through one metering land (m^3/s) for opening |x| and drop dp (signed).
  double orifice_flow(double x_abs, double dp) const;
  // The metering edges' opening for a spool position: 0 within the dead band (overlapped lands),
  // then linear to full opening at full travel.
  double opening(double spool) const;

 private:
  double area_cap_, area_rod_, stroke_, dead_cap_, dead_rod_;
  double kv_, dead_band_, tau_, dp_lam_, leakage_, beta_, p_tank_, p_port_relief_, k_port_relief_, p_cav_;
  double f_coulomb_, f_viscous_, f_stribeck_, v_stribeck_, v_smooth_;
  CylinderHydraulicState s_;
};

class HydraulicSupply {
 public:
  explicit HydraulicSupply(const MachineParams& m, const PlantTruth& truth);
  void step(double dt, double flow_drawn);
  double pressure() const { return p_; }
  void set_pressure(double p) { p_ = p; }
  double relief_flow() const;
  double equilibrium_pressure() const;  // with no flow drawn: all pump flow over the relief

 private:
  double q_pump_, p_relief_, k_relief_, volume_, beta_, p_tank_;
  double p_;
};

}  // namespace exc::plant
