#pragma once
// The simulated machine: MuJoCo multibody (three hinged links, cylinders as spatial tendons),
// our hydraulics per cylinder, sensors, and a wrench at the bucket tip. Step 0.1 ms.
// Knows nothing of the firmware: it takes spool commands and gives sensor counts.
#include <array>
#include <cstdint>
#include <memory>

#include "plant_sim/hydraulics.hpp"
#include "machine_params/machine_params.hpp"
#include "plant_sim/mjcf_builder.hpp"
#include "plant_sim/sensors.hpp"

struct mjModel_;
struct mjData_;

namespace exc::plant {

using Arr3 = std::array<double, 3>;

enum class ActuatorMode {
  kHydraulic,    // valves and cylinders (the real plant)
  kIdealForce,   // cylinder forces set directly (for tests of the control law alone)
  kNone,         // unactuated (energy tests)
};

struct PlantConfig {
  MjcfOptions mjcf;
  ActuatorMode actuator = ActuatorMode::kHydraulic;
  bool friction = true;
  std::uint64_t seed = 1;
};

struct TipWrench {
  double fx = 0, fy = 0, mz = 0;  // N, N, N m, in the base frame, acting on the bucket at its tip
};

class Plant {
 public:
  Plant(const MachineParams& p, const PlantConfig& cfg);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // Places the machine at joint angles q (rad) and rates qd (rad/s).
  void set_joint_state(const Arr3& q, const Arr3& qd);
  // Sets chamber pressures so that the cylinders hold the present pose at rest against gravity
  // (rod chamber at `p_rod_base`, cap chamber balancing); spools neutral.
  void balance_pressures_for_rest(double p_rod_base = 3e6);
  void set_valve_commands(const Arr3& spool);      // normalised -1 .. 1, held until changed
  Arr3 valve_commands() const { return spool_cmd_; }
  void set_cylinder_forces(const Arr3& f);         // kIdealForce mode only
  void set_tip_wrench(const TipWrench& w) { wrench_ = w; }
  void step();                                     // one timestep
  void step_for(double seconds);

  double time() const;
  double timestep() const;
  Arr3 q() const;
  Arr3 qd() const;
  Arr3 tip_pose() const;            // x, y (m) from MuJoCo's tip site, phi = q1 + q2 + q3 (rad)
  Arr3 tip_velocity() const;        // x', y' (m/s) of MuJoCo's tip site, phi' (rad/s)
  Arr3 cylinder_lengths() const;    // m, pin to pin (MuJoCo tendon lengths)
  Arr3 cylinder_rates() const;      // m/s
  Arr3 moment_arms() const;         // dl_i/dq_i (m), MuJoCo tendon Jacobian diagonal
  Arr3 hydraulic_forces() const;    // N, p_cap A_cap - p_rod A_rod
  Arr3 actuator_forces() const { return actuator_force_; }  // N, net force along each cylinder last step
  Arr3 friction_forces() const { return friction_force_; }  // N, last step
  // The true lumped disturbance of eq. 2 (rad/s^2): d = M^-1 (tau_tip - Ja^T F_friction + tau_end_stop),
  // i.e. the joint acceleration from everything but the rigid-body model and the chamber pressures.
  Arr3 true_disturbance() const { return d_true_; }
  TipWrench tip_wrench() const { return wrench_; }
  const HydraulicChannel& channel(int i) const { return channels_[static_cast<std::size_t>(i)]; }
  HydraulicChannel& channel(int i) { return channels_[static_cast<std::size_t>(i)]; }
  const HydraulicSupply& supply() const { return supply_; }
  bool at_end_stop() const;

  SensorReadout read_sensors();
  double energy();  // potential + kinetic (J), MuJoCo's own energy
  const mjModel_* mj_model() const { return m_; }
  mjModel_* mj_model_mutable() { return m_; }  // tests: integrator options
  mjData_* mj_data() { return d_; }

 private:
  void refresh_kinematics();
  MachineParams p_;
  PlantConfig cfg_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::array<HydraulicChannel, 3> channels_;
  HydraulicSupply supply_;
  Sensors sensors_;
  double pressure_offset_;  // Pa, plant_truth: the transducers' zero drift
  TipWrench wrench_;
  Arr3 spool_cmd_{}, force_cmd_{};
  Arr3 actuator_force_{}, friction_force_{}, d_true_{};
  int tip_site_ = -1, bucket_body_ = -1;
};

}  // namespace exc::plant
