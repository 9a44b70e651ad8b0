#include "sim/scenario/scenario.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "firmware/contouring/contour_check.hpp"
#include "firmware/contouring/contouring_presets.hpp"
#include "firmware/model/excavator_model.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "machine_params/toml_reader.hpp"

namespace exc {

Vec3 Scenario::reference_joint_pose(const ExcavatorModel& model, double t) const {
  const ControllerConfig& c = controller;
  if (!c.follows_contour()) return JointReference(c.q_initial, c.q_target, c.move_start, c.move_time).at(t).q;
  const std::optional<Vec3> q = model.inverse_kinematics(c.contour.at(t).r);
  return q ? *q : c.q_initial;
}

DisturbanceStep Scenario::wrench_at(double t) const {
  DisturbanceStep w;
  for (const auto& s : disturbance) {
    if (s.t <= t) w = s;
  }
  if (disturbance.empty() || t < disturbance.front().t) w = DisturbanceStep{};
  return w;
}

namespace {


std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string path_problem(const PathBuildResult& r, std::size_t max_waypoints) {
  const std::string i = std::to_string(r.index);
  switch (r.error) {
    case PathBuildError::kNone: return {};
    case PathBuildError::kTooFewWaypoints: return "waypoints_m: a path needs at least 2 waypoints";
    case PathBuildError::kTooManyWaypoints:
      return "waypoints_m: at most " + std::to_string(max_waypoints) + " waypoints (the firmware's fixed capacity)";
    case PathBuildError::kNonFinite: return "waypoints_m[" + i + "]: not a finite number";
    case PathBuildError::kBadRadius: return "corner_radius_m must be > 0 and transition_m >= 0";
    case PathBuildError::kZeroLeg: return "waypoints_m[" + i + "] and [" + std::to_string(r.index + 1) + "] coincide";
    case PathBuildError::kStraightCorner:
      return "waypoints_m[" + i + "]: the corner turns less than its two transitions (2 transition_m / corner_radius_m rad) "
             "or not at all; remove the waypoint or shorten transition_m";
    case PathBuildError::kReversingCorner: return "waypoints_m[" + i + "]: the corner turns by 175 deg or more";
    case PathBuildError::kLegTooShort:
      return "the leg from waypoints_m[" + i + "] to [" + std::to_string(r.index + 1) +
             "] is shorter than its corners' tangent lengths: lengthen it or reduce corner_radius_m / transition_m";
  }
  return "invalid path";
}

// A contour's keys ([reference] of a scenario, [job] of a job file) read into a job definition:
// whole steps of the bus's resolution, refused by name where a number has finer decimals. The
// contour is then built from it as the controller builds a job sent over the bus, so that the
// two run bit for bit alike. False when a key is missing or out of range (named in problems).
bool read_contour_job(TomlReader& r, bool path, JobDefinition& job, std::vector<std::string>& problems) {
  const std::size_t before = problems.size();
  auto step = [&](const std::string& key, double v, JobField f) {
    const double per_unit = kJobStepsPerUnit[static_cast<std::size_t>(f)];
    if (!to_job_steps(v, per_unit, job[f]))
      problems.push_back(r.path() + "." + key + ": " + fmt(v) + " is not a whole number of the bus's steps (" +
                         fmt(1.0 / per_unit) + "): the job messages carry no finer value");
  };
  job.kind = path ? JobKind::kPath : JobKind::kLine;
  if (!path) {
    const auto p = r.numbers<2>("start_m", -10.0, 10.0);
    step("start_m", p[0], JobField::kLineStartX);
    step("start_m", p[1], JobField::kLineStartY);
    step("slope_deg", r.number("slope_deg", -90.0, 90.0), JobField::kLineSlope);
    step("travel_m", r.number("travel_m", -10.0, 10.0), JobField::kLineTravel);
    step("move_time_s", r.number("move_time_s", 0.01, 3600.0), JobField::kLineMoveTime);
  } else {
    const auto pts = r.points2("waypoints_m", 2, PathGeometry::kMaxWaypoints, -10.0, 10.0);
    step("corner_radius_m", r.number("corner_radius_m", 1e-3, 100.0), JobField::kPathCornerRadius);
    step("transition_m", r.number("transition_m", 0.0, 100.0), JobField::kPathTransition);
    step("speed_m_s", r.number("speed_m_s", 1e-3, 2.0), JobField::kPathSpeed);
    step("ramp_s", r.number("ramp_s", 0.01, 3600.0), JobField::kPathRamp);
    job.point_count = static_cast<std::uint8_t>(std::min(pts.size(), kMaxJobPoints));
    for (std::size_t i = 0; i < job.point_count; ++i)
      for (std::size_t a = 0; a < 2; ++a)
        if (!to_job_steps(pts[i][a], kJobPointStepsPerMetre, job.points[2 * i + a]))
          problems.push_back(r.path() + ".waypoints_m[" + std::to_string(i) + "]: " + fmt(pts[i][a]) +
                             " is not a whole number of the bus's steps (" + fmt(1.0 / kJobPointStepsPerMetre) + " m)");
  }
  step("start_s", r.number("start_s", 0.0, 3600.0), JobField::kStartTime);
  step("bucket_angle_deg", r.number("bucket_angle_deg", -360.0, 360.0), JobField::kBucketAngle);
  return problems.size() == before;
}

// The contour of a job definition read from a file, each refusal in the file's words (`table`:
// the table the keys were in).
void build_contour_job(const JobDefinition& job, const MachineParams& machine, const std::string& table, Contour& out,
                       std::vector<std::string>& problems) {
  const JobBuild b = build_job_contour(job, machine.limits.max_path_curvature, out);
  auto value = [&](JobField f) { return static_cast<double>(job[f]) / kJobStepsPerUnit[static_cast<std::size_t>(f)]; };
  switch (b.result) {
    case JobResult::kAccepted: return;
    case JobResult::kBadGeometry:
      problems.push_back(table + "." + path_problem({static_cast<PathBuildError>(b.detail >> 8), b.detail & 0xFFu},
                                                    PathGeometry::kMaxWaypoints));
      return;
    case JobResult::kCornerTooTight:
      problems.push_back(table + ".corner_radius_m = " + fmt(value(JobField::kPathCornerRadius)) +
                         " is below the machine's limit 1 / limits.max_path_curvature_1_m = " +
                         fmt(1.0 / machine.limits.max_path_curvature) + " m");
      return;
    case JobResult::kRampsDoNotFit:
      problems.push_back(table + ": the path (" + fmt(out.path.geometry.length()) +
                         " m) is shorter than speed_m_s x ramp_s = " +
                         fmt(value(JobField::kPathSpeed) * value(JobField::kPathRamp)) + " m: the ramps do not fit");
      return;
    default: problems.push_back(table + ": " + job_result_name(b.result)); return;  // the reader's ranges hold the rest
  }
}

// The document, or a ConfigError naming the first syntax error's line.
toml::table parse_toml(const std::string& text, const std::string& source) {
  if (std::string bad = toml_unsafe_text(text); !bad.empty()) throw ConfigError(source, {bad});
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << "TOML syntax error at line " << e.source().begin.line << ": " << e.description();
    throw ConfigError(source, {s.str()});
  }
}

BoundFunction read_bound(TomlReader& r, const std::string& key, double to_si, double max, double k) {
  const auto b = r.numbers<2>(key, 0.0, max, to_si);
  BoundFunction f{b[0], b[1], k};
  if (!(b[1] > 0.0) || b[0] < b[1])
    r.problem(r.path() + "." + key + ": needs [b0, binf] with b0 >= binf > 0");
  return f;
}

// [timing]: the actuation delay's histogram (the bench's measured one, or the file's own counts
// per 0.1 ms bin), the share of commands that never arrive, and how often the valves take one.
void read_timing(TomlReader& top, plant::ActuationTiming& t) {
  auto r = top.table("timing");
  const std::string delay = r.string_or("actuation_delay", "none", {"none", "bench", "counts"});
  if (delay == "bench") t.delay_weights = plant::kBenchActuationDelayCounts;
  if (delay == "counts") {
    t.delay_weights = r.numbers<plant::kDelayBins>("actuation_delay_counts", 0.0, 1e12);
    double total = 0;
    for (double w : t.delay_weights) total += w;
    if (!(total > 0.0)) r.problem(r.path() + ".actuation_delay_counts: at least one count must be above 0");
  } else if (r.has("actuation_delay_counts")) {
    r.problem(r.path() + ".actuation_delay_counts: only with actuation_delay = \"counts\"");
  }
  t.missed_command_probability = r.number_or("missed_command_probability", 0.0, 0.0, 0.5);
  if (r.has("valve_update_every_periods"))
    t.valve_update_every_periods = static_cast<std::uint32_t>(r.integer("valve_update_every_periods", 1, 50));
  r.finish();
}

// [controller]'s observer keys (docs/controllers.md "Chatter-free observers").
void read_observer(TomlReader& r, ControllerConfig& cc) {
  std::vector<std::string> names;
  for (const auto& i : kObserverChoices) names.emplace_back(i.name);
  observer_choice_from_name(r.string_or("observer", "preset", names), cc.observer);  // string_or took only these
  cc.super_twisting.disturbance_rate_bound = r.number_or("observer_disturbance_rate_bound_rad_s3", 2000.0, 1.0, 1e7);
  cc.super_twisting.linear_bandwidth = r.number_or("observer_linear_bandwidth_rad_s", 300.0, 0.0, 1e4);
  cc.smo_output_filter = r.number_or("observer_output_filter_ms", 1.0, 0.0, 100.0, 1e-3);
  cc.smo_adaptive.min_cutoff_hz = r.number_or("observer_adaptive_min_cutoff_hz", 3.0, 0.01, 500.0);
  cc.smo_adaptive.cutoff_slope = r.number_or("observer_adaptive_cutoff_slope_hz_s3_rad", 0.025, 0.0, 100.0);
  cc.smo_adaptive.rate_cutoff_hz = r.number_or("observer_adaptive_rate_cutoff_hz", 10.0, 0.01, 500.0);
  cc.smo_adaptive_rate_filter = r.number_or("observer_adaptive_force_rate_filter_ms", 0.5, 0.0, 100.0, 1e-3);
}

// [controller] and [bounds]: the controller's tuning, of a scenario or a tuning file. The
// reference kind must be set already (the checks pair the controller with it).
void read_tuning(TomlReader& top, const std::string& controller_override, ControllerConfig& cc,
                 std::vector<std::string>& problems) {
  {
    auto r = top.table("controller");
    const bool overridden = !controller_override.empty();
    const auto names = controller_kind_names();
    const std::vector<std::string> kinds(names.begin(), names.end());
    std::string kind = r.string("kind", kinds);
    if (overridden) {
      if (controller_kind_from_name(controller_override) == ControllerKind::kNone)
        problems.push_back("controller '" + controller_override + "': expected one of " + controller_kind_list());
      kind = controller_override;
    }
    cc.kind = controller_kind_from_name(kind);
    cc.force_loop.gain = r.number("force_loop_gain_1_s", 1.0, 5000.0);
    cc.force_loop.motion_compensation = r.number_or("force_loop_motion_compensation", 0.5, 0.0, 1.0);
    cc.force_loop.rate_feedforward = r.number_or("force_loop_rate_feedforward", 0.0, 0.0, 1.0);
    cc.force_loop.rate_filter_time_constant = r.number_or("force_loop_rate_filter_ms", 2.0, 0.0, 100.0, 1e-3);
    cc.force_loop.integral_gain = r.number_or("force_loop_integral_gain_1_s2", 0.0, 0.0, 1e7);
    // joint_pd's own keys; read (and so allowed) whatever the kind, used only by joint_pd
    if (r.has("natural_frequency_rad_s") || cc.kind == ControllerKind::kJointPd) {
      cc.pd.natural_frequency = r.number("natural_frequency_rad_s", 0.1, 500.0);
      cc.pd.damping_ratio = r.number("damping_ratio", 0.05, 10.0);
    }
    cc.observer_input = r.string_or("observer_force_input", "measured", {"measured", "commanded"}) == "measured"
                            ? ObserverForceInput::kMeasured
                            : ObserverForceInput::kCommanded;
    cc.velocity_filter = r.number_or("velocity_filter_ms", 5.0, 0.0, 100.0, 1e-3);
    read_observer(r, cc);
    cc.task_frame = r.string_or("task_frame", "moving", {"moving", "switched"}) == "moving" ? TaskFrameMode::kMoving
                                                                                           : TaskFrameMode::kSwitched;
    // The supervisor's barrier fault (docs/safety.md): "fault" on a machine; "record" for a bench
    // that compares laws past their bounds (the crossing is then counted, not acted upon).
    cc.barrier_fault = r.string_or("barrier_crossing", "fault", {"fault", "record"}) == "fault";
    r.finish();
    if (cc.contouring() && !cc.follows_contour())
      problems.push_back("controller '" + kind +
                         "' follows a contour: reference.kind must be line_contour or path_contour");
    if (!cc.contouring() && cc.follows_contour())
      problems.push_back(std::string("controller 'joint_pd' follows joint references: it cannot run ") +
                         (cc.reference == ReferenceKind::kJobs           ? "jobs (a contouring controller runs them)"
                          : cc.reference == ReferenceKind::kLineContour ? "reference.kind = line_contour"
                                                                         : "reference.kind = path_contour"));
  }
  if (cc.contouring() || top.has("bounds")) {
    auto r = top.table("bounds");
    const double k = r.number("decay_rate_1_s", 0.0, 1000.0);
    cc.bounds[0] = read_bound(r, "normal_mm", 1e-3, 1e4, k);
    cc.bounds[1] = read_bound(r, "tangential_mm", 1e-3, 1e4, k);
    cc.bounds[2] = read_bound(r, "orientation_rad", 1.0, 3.0, k);
    cc.barrier_weight = r.number("barrier_weight_m2_s2", 1e-12, 1e3);
    cc.barrier_clamp_fraction = r.number_or("barrier_clamp_fraction", 0.01, 1e-6, 0.5);
    r.finish();
  }
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& source, const MachineParams& machine,
                        const std::string& controller_override) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> problems;
  TomlReader top(&root, "", &problems);
  Scenario sc;
  {
    auto r = top.table("scenario");
    sc.name = r.string("name", {});
    sc.duration = r.number("duration_s", 0.01, 3600.0);
    sc.seed = static_cast<std::uint64_t>(r.integer("seed", 0, 1ll << 62));
    sc.settle_window = r.number_or("settle_window_s", 1.0, 0.01, 3600.0);
    r.finish();
    for (char c : sc.name)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
        problems.push_back("scenario.name: only letters, digits, '_' and '-' (it names output files)");
    if (sc.duration > 0 && sc.settle_window > sc.duration) problems.push_back("scenario.settle_window_s exceeds scenario.duration_s");
  }
  const ExcavatorModel model(machine);
  const JointRange range = allowed_joint_range(model, machine.limits);
  auto range_problem = [&](int joint, double angle) -> std::string {
    const auto i = static_cast<std::size_t>(joint);
    return std::string(kJointNames[i]) + " angle " + fmt(angle / kRadPerDeg) +
           " deg is outside the stroke-limited range less the margin (" + fmt(range.lower[joint] / kRadPerDeg) + ".." +
           fmt(range.upper[joint] / kRadPerDeg) + " deg)";
  };
  auto check_pose = [&](const Vec3& q, const std::string& key) {
    if (const int i = joint_outside_range(q, range); i >= 0) problems.push_back(key + ": " + range_problem(i, q[i]));
  };

  bool have_initial = false;
  if (top.has("initial")) {
    auto r = top.table("initial");
    const auto q = r.numbers<3>("q_deg", -360.0, 360.0, kRadPerDeg);
    sc.controller.q_initial = Vec3(q[0], q[1], q[2]);
    r.finish();
    have_initial = true;
    if (problems.empty()) check_pose(sc.controller.q_initial, "initial.q_deg");
  }
  {
    auto r = top.table("reference");
    const std::string kind = r.string("kind", {"hold", "joint_move", "line_contour", "path_contour"});
    sc.controller.q_target = sc.controller.q_initial;
    if (kind == "hold") sc.controller.reference = ReferenceKind::kHold;
    if (kind == "joint_move") {
      sc.controller.reference = ReferenceKind::kJointMove;
      const auto q = r.numbers<3>("target_q_deg", -360.0, 360.0, kRadPerDeg);
      sc.controller.q_target = Vec3(q[0], q[1], q[2]);
      sc.controller.move_start = r.number("start_s", 0.0, 3600.0);
      sc.controller.move_time = r.number("move_time_s", 0.01, 3600.0);
      if (problems.empty()) check_pose(sc.controller.q_target, "reference.target_q_deg");
    }
    if (kind == "line_contour" || kind == "path_contour") {
      sc.controller.reference = kind == "line_contour" ? ReferenceKind::kLineContour : ReferenceKind::kPathContour;
      JobDefinition& job = sc.job.emplace();
      if (read_contour_job(r, kind == "path_contour", job, problems) && problems.empty())
        build_contour_job(job, machine, r.path(), sc.controller.contour, problems);
    }
    if ((kind == "hold" || kind == "joint_move") && !have_initial)
      problems.push_back("initial.q_deg: required for a '" + kind + "' reference");
    r.finish();
  }
  if (sc.controller.follows_contour() && problems.empty()) {
    // Every point of the contour reachable inside the joints' ranges and the tip box, a path's
    // joint rates within the speed limits: the firmware's check (the ECU's own), worded here.
    const ContourCheckResult c = check_contour(model, machine.limits, sc.controller.contour);
    const std::string where = "reference: contour point (" + fmt(c.r.x()) + ", " + fmt(c.r.y()) + ") m";
    switch (c.problem) {
      case ContourProblem::kNone:
        if (!have_initial) sc.controller.q_initial = c.start_q;
        break;
      case ContourProblem::kOutsideTipBox: problems.push_back(where + " is outside the tip box of [limits]"); break;
      case ContourProblem::kOutOfReach:
        problems.push_back(where + " with bucket angle " + fmt(c.r.z() / kRadPerDeg) + " deg is out of reach");
        break;
      case ContourProblem::kJointRange: problems.push_back(where + ": " + range_problem(c.joint, c.value)); break;
      case ContourProblem::kJointSpeed:
        problems.push_back(where + ": the " + std::string(kJointNames[static_cast<std::size_t>(c.joint)]) +
                           " would turn at " + fmt(std::abs(c.value) / kRadPerDeg) +
                           " deg/s, over limits.joint_speed_limit_deg_s: lower speed_m_s");
        break;
    }
  }
  read_tuning(top, controller_override, sc.controller, problems);
  double last_t = -1.0;
  for (auto& r : top.array_of_tables("disturbance")) {
    DisturbanceStep s;
    s.t = r.number("t_s", 0.0, 3600.0);
    const auto w = r.numbers<3>("wrench_N_N_Nm", -1e5, 1e5);
    s.fx = w[0];
    s.fy = w[1];
    s.mz = w[2];
    r.finish();
    if (s.t <= last_t) problems.push_back(r.path() + ".t_s: steps must be in increasing time order");
    last_t = s.t;
    sc.disturbance.push_back(s);
  }
  if (top.has("soil")) {
    auto r = top.table("soil");
    plant::SoilParams& soil = sc.soil.emplace();
    soil.ground_level = r.number("ground_level_m", -10.0, 10.0);
    soil.resistance = r.number("resistance_N_m", 0.0, 1e6);
    soil.noise_fraction = r.number_or("noise_fraction", 0.0, 0.0, 1.0);
    soil.noise_time_constant = r.number_or("noise_time_constant_ms", 50.0, 1.0, 1e4, 1e-3);
    soil.speed_regularisation = r.number_or("speed_regularisation_m_s", 0.01, 1e-4, 1.0);
    r.finish();
  }
  if (top.has("timing")) read_timing(top, sc.timing);
  top.finish();

  // The barrier law has no meaning where an error starts on or past its bound, and the
  // controller would begin with the approach move there: the same check
  // (ContouringController::check_start on the configuration the controller node builds) refuses
  // the file here, naming the bound.
  if (problems.empty() && sc.controller.contouring()) {
    const auto preset = *controller_kind_preset(sc.controller.kind);
    ContouringConfig cfg = table2_contouring_config(preset, sc.controller.bounds, sc.controller.barrier_weight);
    cfg.barrier_clamp_fraction = sc.controller.barrier_clamp_fraction;
    cfg.frame = sc.controller.task_frame;
    const ContouringController c(model, sc.controller.contour, cfg);
    const StartCheck s = c.check_start(sc.controller.q_initial);
    if (s.channel >= 0) {
      static constexpr std::array<const char*, 3> kKeys{"normal_mm", "tangential_mm", "orientation_rad"};
      static constexpr std::array<const char*, 3> kSymbols{"n", "t", "phi"};
      const std::string pose = have_initial ? "initial.q_deg = [" + fmt(sc.controller.q_initial[0] / kRadPerDeg) + ", " +
                                                  fmt(sc.controller.q_initial[1] / kRadPerDeg) + ", " + fmt(sc.controller.q_initial[2] / kRadPerDeg) + "]"
                                            : std::string("the reference's start (inverse kinematics)");
      for (int i = s.channel; i < 3; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        if (cfg.law[ui] != ChannelLaw::kBarrier || std::abs(s.eps[i]) < s.bound[i]) continue;
        const double scale = i < 2 ? 1e3 : 1.0;  // the file's units: mm, rad
        const std::string unit = i < 2 ? " mm" : " rad", sym = kSymbols[ui];
        problems.push_back("bounds." + std::string(kKeys[ui]) + "[0] (b0): |eps_" + sym + "(0)| = " +
                           fmt(std::abs(s.eps[i]) * scale) + unit + " >= b_" + sym + "(0) = " + fmt(s.bound[i] * scale) +
                           unit + " at " + pose + ": the tip starts outside the bound around the reference's start, " +
                           "where the barrier law of '" + std::string(controller_kind_name(sc.controller.kind)) +
                           "' cannot start: armed there, the controller would first approach the start, and a " +
                           "scenario measures the law from its start (widen b0, or start on the contour)");
      }
    }
  }
  if (!problems.empty()) throw ConfigError(source, std::move(problems));
  return sc;
}

ControllerConfig parse_tuning(const std::string& text, const std::string& source, const std::string& controller_override) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> problems;
  TomlReader top(&root, "", &problems);
  ControllerConfig cc;
  cc.reference = ReferenceKind::kJobs;
  read_tuning(top, controller_override, cc, problems);
  top.finish();  // anything else (a [reference], a disturbance) is a scenario's, not the ECU's
  if (!problems.empty()) throw ConfigError(source, std::move(problems));
  return cc;
}

ControllerConfig load_tuning(const std::string& path, const std::string& controller_override) {
  return parse_tuning(read_text_file(path), path, controller_override);
}

std::string tuning_of_scenario(const std::string& text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  toml::table tuning;
  for (const char* name : {"controller", "bounds"})
    if (const toml::table* t = root[name].as_table()) tuning.insert(name, *t);
  std::ostringstream out;
  out << "# The tuning of " << source << " ([controller], [bounds]), for excavator_controller --tuning.\n"
      << "# Written by the bench; numbers in 17 digits, so that each reads back as the same double.\n"
      << tuning << "\n";
  return out.str();
}

JobDefinition parse_job_file(const std::string& text, const std::string& source, const MachineParams& machine) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> problems;
  TomlReader top(&root, "", &problems);
  JobDefinition job;
  {
    auto r = top.table("job");
    const std::string kind = r.string("kind", {"line_contour", "path_contour"});
    job.slot = static_cast<std::uint8_t>(r.integer("slot", 1, static_cast<long long>(kJobSlots)));
    if (read_contour_job(r, kind == "path_contour", job, problems) && problems.empty()) {
      Contour c;
      build_contour_job(job, machine, r.path(), c, problems);
      if (problems.empty()) {
        const ContourCheckResult check = check_contour(ExcavatorModel(machine), machine.limits, c);
        if (!check.ok())
          problems.push_back(r.path() + ": the contour fails the controller's check (" +
                             job_result_name(job_result_of(check.problem)) +
                             ") at (" + fmt(check.r.x()) + ", " + fmt(check.r.y()) + ") m");
      }
    }
    r.finish();
  }
  top.finish();
  if (!problems.empty()) throw ConfigError(source, std::move(problems));
  return job;
}

JobDefinition load_job_file(const std::string& path, const MachineParams& machine) {
  return parse_job_file(read_text_file(path), path, machine);
}

Scenario load_scenario(const std::string& path, const MachineParams& machine, const std::string& controller_override) {
  return parse_scenario(read_text_file(path), path, machine, controller_override);
}

std::string read_text_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path, {"cannot open the file"});
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace exc
