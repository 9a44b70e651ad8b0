#include "plant_sim/plant.hpp"

#include <mujoco/mujoco.h>

#include <cstring>
#include <stdexcept>
#include <string>

namespace exc::plant {

namespace {
mjModel* load_from_string(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "excavator.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("MuJoCo: cannot create the in-memory MJCF file");
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char err[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!m) throw std::runtime_error(std::string("MuJoCo could not load the generated MJCF: ") + err);
  return m;
}
}  // namespace

Plant::Plant(const MachineParams& p, const PlantConfig& cfg)
    : p_(p),
      cfg_(cfg),
      channels_{HydraulicChannel(p.cylinders[0], p, p.plant_truth), HydraulicChannel(p.cylinders[1], p, p.plant_truth),
                HydraulicChannel(p.cylinders[2], p, p.plant_truth)},
      supply_(p, p.plant_truth),
      sensors_(p.sensors, cfg.seed),
      pressure_offset_(p.plant_truth.pressure_sensor_offset) {
  m_ = load_from_string(build_mjcf(p, cfg.mjcf));
  d_ = mj_makeData(m_);
  if (m_->nv != 3 || m_->ntendon != 3) throw std::runtime_error("generated MJCF must have 3 joints and 3 tendons");
  tip_site_ = mj_name2id(m_, mjOBJ_SITE, "tip");
  bucket_body_ = mj_name2id(m_, mjOBJ_BODY, "bucket");
  refresh_kinematics();
}

Plant::~Plant() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

void Plant::refresh_kinematics() { mj_forward(m_, d_); }

void Plant::set_joint_state(const Arr3& q, const Arr3& qd) {
  for (int i = 0; i < 3; ++i) {
    d_->qpos[i] = q[static_cast<std::size_t>(i)];
    d_->qvel[i] = qd[static_cast<std::size_t>(i)];
  }
  refresh_kinematics();
}

void Plant::balance_pressures_for_rest(double p_rod_base) {
  // At rest the cylinders must supply Ja^T F = G, i.e. F_i = qfrc_bias_i / (dl_i/dq_i).
  refresh_kinematics();
  const Arr3 arm = moment_arms();
  for (int i = 0; i < 3; ++i) {
    auto& ch = channels_[static_cast<std::size_t>(i)];
    const double f = d_->qfrc_bias[i] / arm[static_cast<std::size_t>(i)];
    CylinderHydraulicState s;
    s.spool = 0;
    s.p_rod = p_rod_base;
    s.p_cap = (f + ch.area_rod() * p_rod_base) / ch.area_cap();
    if (s.p_cap < p_rod_base) {  // pulling: keep the cap side at the base pressure instead
      s.p_cap = p_rod_base;
      s.p_rod = (ch.area_cap() * p_rod_base - f) / ch.area_rod();
    }
    ch.set_state(s);
  }
}

void Plant::set_valve_commands(const Arr3& spool) { spool_cmd_ = spool; }
void Plant::set_cylinder_forces(const Arr3& f) { force_cmd_ = f; }

double Plant::time() const { return d_->time; }
double Plant::timestep() const { return m_->opt.timestep; }

Arr3 Plant::q() const { return {d_->qpos[0], d_->qpos[1], d_->qpos[2]}; }
Arr3 Plant::qd() const { return {d_->qvel[0], d_->qvel[1], d_->qvel[2]}; }
Arr3 Plant::tip_pose() const {
  const double* x = d_->site_xpos + 3 * tip_site_;
  return {x[0], x[1], d_->qpos[0] + d_->qpos[1] + d_->qpos[2]};
}
Arr3 Plant::tip_velocity() const {
  mjtNum v[6];  // rotational, then translational, world frame
  mj_objectVelocity(m_, d_, mjOBJ_SITE, tip_site_, v, 0);
  return {v[3], v[4], d_->qvel[0] + d_->qvel[1] + d_->qvel[2]};
}
Arr3 Plant::cylinder_lengths() const { return {d_->ten_length[0], d_->ten_length[1], d_->ten_length[2]}; }
Arr3 Plant::cylinder_rates() const { return {d_->ten_velocity[0], d_->ten_velocity[1], d_->ten_velocity[2]}; }
Arr3 Plant::moment_arms() const {
  // Dense tendon Jacobian (nv = 3 is below MuJoCo's sparse threshold): row i, column i.
  return {d_->ten_J[0 * 3 + 0], d_->ten_J[1 * 3 + 1], d_->ten_J[2 * 3 + 2]};
}
Arr3 Plant::hydraulic_forces() const {
  return {channels_[0].hydraulic_force(), channels_[1].hydraulic_force(), channels_[2].hydraulic_force()};
}

bool Plant::at_end_stop() const {
  for (int i = 0; i < 3; ++i) {
    const double y = d_->ten_length[i] - p_.cylinders[static_cast<std::size_t>(i)].retracted_length;
    if (y <= 0.0 || y >= p_.cylinders[static_cast<std::size_t>(i)].stroke) return true;
  }
  return false;
}

void Plant::step() {
  // Position/velocity stage at the present state: tendon lengths, rates, Jacobian, bias forces.
  mj_step1(m_, d_);
  const double dt = m_->opt.timestep;
  const Arr3 len = cylinder_lengths(), rate = cylinder_rates();
  Arr3 f_net{}, f_fric{};
  for (std::size_t i = 0; i < 3; ++i) {
    f_fric[i] = cfg_.friction ? channels_[i].friction_force(rate[i]) : 0.0;
    switch (cfg_.actuator) {
      case ActuatorMode::kHydraulic: f_net[i] = channels_[i].hydraulic_force() - f_fric[i]; break;
      case ActuatorMode::kIdealForce: f_net[i] = force_cmd_[i] - f_fric[i]; break;
      case ActuatorMode::kNone: f_net[i] = -f_fric[i]; break;
    }
  }
  // Cylinder forces enter as joint torques Ja^T F, Ja from MuJoCo's tendon Jacobian.
  mju_zero(d_->qfrc_applied, m_->nv);
  for (int t = 0; t < 3; ++t)
    for (int j = 0; j < 3; ++j) d_->qfrc_applied[j] += d_->ten_J[t * 3 + j] * f_net[static_cast<std::size_t>(t)];
  mjtNum tau_tip[3] = {0, 0, 0};
  const mjtNum force[3] = {wrench_.fx, wrench_.fy, 0.0};
  const mjtNum torque[3] = {0.0, 0.0, wrench_.mz};
  mj_applyFT(m_, d_, force, torque, d_->site_xpos + 3 * tip_site_, bucket_body_, tau_tip);
  for (int j = 0; j < 3; ++j) d_->qfrc_applied[j] += tau_tip[j];

  mj_step2(m_, d_);

  // The lumped disturbance from the forces that acted over this step (same factorised M).
  mjtNum tau_d[3], acc_d[3];
  for (int j = 0; j < 3; ++j) {
    tau_d[j] = tau_tip[j] + d_->qfrc_constraint[j];
    for (int t = 0; t < 3; ++t) tau_d[j] -= d_->ten_J[t * 3 + j] * f_fric[static_cast<std::size_t>(t)];
  }
  mj_solveM(m_, d_, acc_d, tau_d, 1);
  for (std::size_t j = 0; j < 3; ++j) d_true_[j] = acc_d[j];
  actuator_force_ = f_net;
  friction_force_ = f_fric;

  if (cfg_.actuator == ActuatorMode::kHydraulic) {
    double drawn = 0.0;
    for (std::size_t i = 0; i < 3; ++i)
      drawn += channels_[i].step(dt, spool_cmd_[i], len[i] - p_.cylinders[i].retracted_length, rate[i],
                                 supply_.pressure());
    supply_.step(dt, drawn);
  }
}

void Plant::step_for(double seconds) {
  const long n = std::lround(seconds / m_->opt.timestep);
  for (long k = 0; k < n; ++k) step();
}

SensorReadout Plant::read_sensors() {
  SensorReadout r;
  for (std::size_t i = 0; i < 3; ++i) {
    r.encoder_counts[i] = sensors_.encoder(d_->qpos[i]);
    r.p_cap_counts[i] = sensors_.pressure(channels_[i].state().p_cap + pressure_offset_);
    r.p_rod_counts[i] = sensors_.pressure(channels_[i].state().p_rod + pressure_offset_);
  }
  return r;
}

double Plant::energy() {
  // The MJCF leaves MuJoCo's energy flag off (it would compute the energy at every step), and
  // the two functions compute nothing without it: set for this call only.
  const int flags = m_->opt.enableflags;
  m_->opt.enableflags |= mjENBL_ENERGY;
  mj_energyPos(m_, d_);
  mj_energyVel(m_, d_);
  m_->opt.enableflags = flags;
  return d_->energy[0] + d_->energy[1];
}

}  // namespace exc::plant
