#include "scenario.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <numbers>
#include <sstream>

#include "excavator_model.hpp"
#include "machine_params_toml.hpp"
#include "toml_reader.hpp"

namespace exc {

DisturbanceStep Scenario::wrench_at(double t) const {
  DisturbanceStep w;
  for (const auto& s : disturbance) {
    if (s.t <= t) w = s;
  }
  if (disturbance.empty() || t < disturbance.front().t) w = DisturbanceStep{};
  return w;
}

Scenario parse_scenario(const std::string& text, const std::string& source, const MachineParams& machine) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << "TOML syntax error at line " << e.source().begin.line << ": " << e.description();
    throw ConfigError(source, {s.str()});
  }
  constexpr double kDeg = std::numbers::pi / 180.0;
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
  const Vec3 lo = model.joint_lower_limits(), hi = model.joint_upper_limits();
  auto check_pose = [&](const Vec3& q, const std::string& key) {
    for (int i = 0; i < 3; ++i)
      if (q[i] <= lo[i] + machine.limits.joint_margin || q[i] >= hi[i] - machine.limits.joint_margin)
        problems.push_back(key + "[" + std::to_string(i) + "] = " + std::to_string(q[i] / kDeg) +
                           " deg is outside the stroke-limited range less the margin (" +
                           std::to_string((lo[i] + machine.limits.joint_margin) / kDeg) + ".." +
                           std::to_string((hi[i] - machine.limits.joint_margin) / kDeg) + " deg)");
  };
  {
    auto r = top.table("initial");
    const auto q = r.numbers<3>("q_deg", -360.0, 360.0, kDeg);
    sc.q_initial = Vec3(q[0], q[1], q[2]);
    r.finish();
    if (problems.empty()) check_pose(sc.q_initial, "initial.q_deg");
  }
  {
    auto r = top.table("reference");
    const std::string kind = r.string("kind", {"hold", "joint_move"});
    sc.q_target = sc.q_initial;
    if (kind == "joint_move") {
      const auto q = r.numbers<3>("target_q_deg", -360.0, 360.0, kDeg);
      sc.q_target = Vec3(q[0], q[1], q[2]);
      sc.move_start = r.number("start_s", 0.0, 3600.0);
      sc.move_time = r.number("move_time_s", 0.01, 3600.0);
      if (problems.empty()) check_pose(sc.q_target, "reference.target_q_deg");
    }
    r.finish();
  }
  {
    auto r = top.table("controller");
    r.string("kind", {"joint_pd"});
    sc.pd.natural_frequency = r.number("natural_frequency_rad_s", 0.1, 500.0);
    sc.pd.damping_ratio = r.number("damping_ratio", 0.05, 10.0);
    sc.force_loop.gain = r.number("force_loop_gain_1_s", 1.0, 5000.0);
    sc.force_loop.motion_compensation = r.number_or("force_loop_motion_compensation", 0.5, 0.0, 1.0);
    sc.velocity_filter = r.number_or("velocity_filter_ms", 5.0, 0.0, 100.0, 1e-3);
    r.finish();
  }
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
  top.finish();
  if (!problems.empty()) throw ConfigError(source, std::move(problems));
  return sc;
}

Scenario load_scenario(const std::string& path, const MachineParams& machine) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path, {"cannot open the file"});
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_scenario(ss.str(), path, machine);
}

}  // namespace exc
