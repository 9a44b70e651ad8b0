#pragma once
// A run's scenario: duration, seed, initial pose, reference, controller and the tip disturbance
// profile. Read from scenarios/*.toml with the same validation as the machine file: every
// problem is named, all at once, and nothing runs until there are none.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "firmware/model/excavator_model.hpp"
#include "firmware/model/types.hpp"
#include "firmware/job/job_definition.hpp"
#include "firmware/node/controller_config.hpp"
#include "machine_params/machine_params.hpp"
#include "plant_sim/actuation_timing.hpp"
#include "plant_sim/soil_params.hpp"

namespace exc {

struct DisturbanceStep {
  double t = 0;                   // s, from this time until the next step
  double fx = 0, fy = 0, mz = 0;  // N, N, N m at the bucket tip, base frame
};

// The controller node's settings ([initial], [reference], [controller], [bounds]) and the
// plant's and bench's (duration, seed, disturbance, soil, the metrics' settle window).
struct Scenario {
  std::string name;
  double duration = 10.0;         // s
  std::uint64_t seed = 1;
  ControllerConfig controller;
  // The contour as the bus carries it (slot 1), when the reference is one: what the bench sends
  // as a job, and what controller.contour was built from.
  std::optional<JobDefinition> job;
  std::vector<DisturbanceStep> disturbance;  // sorted by time
  // Soil resistance at the bucket tip (plant side), when the file has [soil]: below the ground
  // level a force against the direction of travel, proportional to the depth, with a slowly
  // varying random factor (plant_sim/soil_resistance.hpp).
  std::optional<plant::SoilParams> soil;
  double settle_window = 1.0;     // s: the steady-state window is the run's last this-many seconds
  // [timing]: a random actuation delay and missed commands the plant node imposes (seeded from
  // the scenario's seed); none without the table.
  plant::ActuationTiming timing;

  DisturbanceStep wrench_at(double t) const;
  // The joint angles that put the machine exactly on the reference at t s after arming (inverse
  // kinematics of the contour; the joint reference otherwise): a measurement source for
  // fixtures and tests that need a machine following its reference. q_initial where out of reach.
  Vec3 reference_joint_pose(const ExcavatorModel& model, double t) const;
};

// controller_override, when not empty, replaces [controller].kind before validation.
Scenario parse_scenario(const std::string& toml_text, const std::string& source_name, const MachineParams& machine,
                        const std::string& controller_override = {});
Scenario load_scenario(const std::string& path, const MachineParams& machine,
                       const std::string& controller_override = {});

// A tuning file: a scenario's [controller] and [bounds] and nothing else, what the ECU program
// starts with when its contours come over the bus as jobs (reference kind kJobs; a contouring
// controller, joint_pd refused). controller_override as for a scenario. Throws ConfigError.
ControllerConfig parse_tuning(const std::string& toml_text, const std::string& source_name,
                              const std::string& controller_override = {});
ControllerConfig load_tuning(const std::string& path, const std::string& controller_override = {});
// A scenario file's tuning ([controller], [bounds]) as a tuning file's text: what the bench
// gives its controller process. Every number reads back as the same double.
std::string tuning_of_scenario(const std::string& scenario_text, const std::string& source_name);
// The whole file as text; ConfigError if it cannot be opened.
std::string read_text_file(const std::string& path);

// A job file (for excavator_operator --job): a [job] table with `kind` ("line_contour" or
// "path_contour"), `slot` (1..16) and the contour keys of a scenario's [reference], checked as
// the controller checks a job it receives. Throws ConfigError naming every problem.
JobDefinition parse_job_file(const std::string& toml_text, const std::string& source_name, const MachineParams& machine);
JobDefinition load_job_file(const std::string& path, const MachineParams& machine);

}  // namespace exc
