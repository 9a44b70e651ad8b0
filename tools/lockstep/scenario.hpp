#pragma once
// A run's scenario: duration, seed, initial pose, reference, controller settings and the tip
// disturbance profile. Read from scenarios/*.toml with the same validation as the machine file.
#include <cstdint>
#include <string>
#include <vector>

#include "force_loop.hpp"
#include "joint_pd_controller.hpp"
#include "machine_params.hpp"
#include "types.hpp"

namespace exc {

struct DisturbanceStep {
  double t = 0;                   // s, from this time until the next step
  double fx = 0, fy = 0, mz = 0;  // N, N, N m at the bucket tip, base frame
};

struct Scenario {
  std::string name;
  double duration = 10.0;         // s
  std::uint64_t seed = 1;
  Vec3 q_initial = Vec3::Zero();  // rad
  Vec3 q_target = Vec3::Zero();   // rad (equal to q_initial for a hold)
  double move_start = 0, move_time = 1;  // s
  JointPdGains pd;
  ForceLoopConfig force_loop;
  double velocity_filter = 0.005;  // s, time constant of the encoder-difference filter
  std::vector<DisturbanceStep> disturbance;  // sorted by time
  double settle_window = 1.0;     // s: the summary's steady-state window is the run's last this-many seconds

  DisturbanceStep wrench_at(double t) const;
};

Scenario parse_scenario(const std::string& toml_text, const std::string& source_name, const MachineParams& machine);
Scenario load_scenario(const std::string& path, const MachineParams& machine);

}  // namespace exc
