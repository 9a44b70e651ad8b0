// The configuration readers refuse what cannot run, naming the key and the value:
//  - every table of config/machine.toml and of every scenarios/*.toml refuses a key it does not
//    know, by its full name;
//  - every number in those files has a range: far out of it on either side, NaN and infinity
//    are each refused naming the key (so no gain, bound or time constant goes unchecked);
//  - the times that must be positive (durations, move and ramp times, time constants) refuse 0;
//  - a contouring scenario whose initial pose puts an error on or past its bound at t = 0 is
//    refused at load, naming the bound's key, |eps_i(0)| and b_i(0); and it is refused exactly
//    where the controller node itself would begin with the approach move: the same check; and a
//    --task-frame override after the load cannot change that verdict.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/LU>
#include <toml++/toml.h>

#include "firmware/node/controller_node.hpp"
#include "protocol/dbc.hpp"
#include "firmware/model/excavator_model.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "machine_params/sensor_scaling.hpp"
#include "sim/scenario/scenario.hpp"
#include "firmware/contouring/task_frame.hpp"

namespace {

using exc::kRadPerDeg;


std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

const exc::MachineParams& machine() {
  static const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  return m;
}

std::vector<std::string> scenario_files() {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(EXC_SOURCE_DIR "/scenarios"))
    if (e.path().extension() == ".toml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

// The problems a text is refused with (empty: it loads).
using Reader = std::function<void(const std::string&)>;
std::vector<std::string> problems_of(const Reader& read, const std::string& text) {
  try {
    read(text);
  } catch (const exc::ConfigError& e) {
    return e.problems();
  }
  return {};
}
Reader machine_reader() {
  return [](const std::string& t) { exc::parse_machine_params(t, "machine.toml"); };
}
Reader scenario_reader() {
  return [](const std::string& t) { exc::parse_scenario(t, "scenario.toml", machine()); };
}
Reader tuning_reader() {
  return [](const std::string& t) { exc::parse_tuning(t, "tuning.toml"); };
}
constexpr const char* kTuningFile = EXC_SOURCE_DIR "/config/tuning.toml";

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& p : v) s += "\n  " + p;
  return s;
}

// Where a node sits in a document, and its name as the readers write it: "a.b", "a[0]", "a[0][1]".
struct Step {
  std::string key;
  std::size_t index = 0;
  bool is_index = false;
};
struct Place {
  std::vector<Step> steps;
  std::string name;
};

void collect(const toml::node& n, std::vector<Step>& steps, const std::string& name, std::vector<Place>& tables,
             std::vector<Place>& numbers) {
  if (const toml::table* t = n.as_table()) {
    tables.push_back({steps, name});
    for (const auto& [k, v] : *t) {
      steps.push_back({std::string(k.str()), 0, false});
      collect(v, steps, name.empty() ? std::string(k.str()) : name + "." + std::string(k.str()), tables, numbers);
      steps.pop_back();
    }
  } else if (const toml::array* a = n.as_array()) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      steps.push_back({{}, i, true});
      collect(*a->get(i), steps, name + "[" + std::to_string(i) + "]", tables, numbers);
      steps.pop_back();
    }
  } else if (n.is_integer() || n.is_floating_point()) {
    numbers.push_back({steps, name});
  }
}

// The node the first `count` steps lead to (nullptr where there is none).
const toml::node* at(const toml::table& root, const std::vector<Step>& steps, std::size_t count) {
  const toml::node* n = &root;
  for (std::size_t i = 0; i < count && n; ++i)
    n = steps[i].is_index ? (n->as_array() ? n->as_array()->get(steps[i].index) : nullptr)
                          : (n->as_table() ? n->as_table()->get(steps[i].key) : nullptr);
  return n;
}
toml::node& at(toml::table& root, const std::vector<Step>& steps, std::size_t count) {
  return *const_cast<toml::node*>(at(static_cast<const toml::table&>(root), steps, count));
}

template <typename T>
std::string with_value(const toml::table& doc, const Place& p, T value) {
  toml::table copy = doc;
  toml::node& parent = at(copy, p.steps, p.steps.size() - 1);
  const Step& last = p.steps.back();
  if (last.is_index) {
    toml::array& a = *parent.as_array();
    a.replace(a.cbegin() + static_cast<std::ptrdiff_t>(last.index), value);
  } else {
    parent.as_table()->insert_or_assign(last.key, value);
  }
  std::ostringstream s;
  s << copy;
  return s.str();
}

std::string with_unknown_key(const toml::table& doc, const Place& p) {
  toml::table copy = doc;
  at(copy, p.steps, p.steps.size()).as_table()->insert_or_assign("zz_unknown_key", 1);
  std::ostringstream s;
  s << copy;
  return s.str();
}

std::string text_of(const toml::table& doc) {
  std::ostringstream s;
  s << doc;
  return s.str();
}

// Every table refuses an unknown key, named in full.
void expect_unknown_keys_refused(const std::string& file, const Reader& read) {
  const toml::table doc = toml::parse(slurp(file), file);
  ASSERT_EQ(problems_of(read, text_of(doc)), std::vector<std::string>{}) << file << " (written back) does not load";
  std::vector<Step> steps;
  std::vector<Place> tables, numbers;
  collect(doc, steps, "", tables, numbers);
  ASSERT_GE(tables.size(), 3u) << file;
  for (const Place& t : tables) {
    const std::string want = (t.name.empty() ? "" : t.name + ".") + "zz_unknown_key: unknown key";
    const auto problems = problems_of(read, with_unknown_key(doc, t));
    EXPECT_NE(std::find(problems.begin(), problems.end(), want), problems.end())
        << file << ": no \"" << want << "\" among:" << joined(problems);
  }
}

// Every number has a range: far outside it on either side, NaN and infinity are refused naming it.
void expect_every_number_has_a_range(const std::string& file, const Reader& read) {
  const toml::table doc = toml::parse(slurp(file), file);
  std::vector<Step> steps;
  std::vector<Place> tables, numbers;
  collect(doc, steps, "", tables, numbers);
  ASSERT_GE(numbers.size(), 5u) << file;
  const auto expect_refused = [&](const Place& p, const std::string& text, const std::string& what) {
    const auto problems = problems_of(read, text);
    bool named = false;
    for (const auto& s : problems)
      named = named || (s.rfind(p.name + " = ", 0) == 0 && s.find("is out of range") != std::string::npos);
    EXPECT_TRUE(named) << file << ": " << p.name << " = " << what << " is not refused by name; problems:" << joined(problems);
  };
  for (const Place& p : numbers) {
    if (at(doc, p.steps, p.steps.size())->is_integer()) {
      expect_refused(p, with_value(doc, p, std::numeric_limits<std::int64_t>::max()), "INT64_MAX");
      expect_refused(p, with_value(doc, p, std::numeric_limits<std::int64_t>::min()), "INT64_MIN");
    } else {
      expect_refused(p, with_value(doc, p, 1e300), "1e300");
      expect_refused(p, with_value(doc, p, -1e300), "-1e300");
      expect_refused(p, with_value(doc, p, std::numeric_limits<double>::quiet_NaN()), "nan");
      expect_refused(p, with_value(doc, p, std::numeric_limits<double>::infinity()), "inf");
    }
  }
}

TEST(MachineFile, EveryTableRefusesAnUnknownKey) {
  expect_unknown_keys_refused(exc::default_machine_params_path(), machine_reader());
}

TEST(MachineFile, EveryNumberHasARangeAndNaNIsRefused) {
  expect_every_number_has_a_range(exc::default_machine_params_path(), machine_reader());
}

TEST(ScenarioFiles, EveryTableRefusesAnUnknownKey) {
  const auto files = scenario_files();
  ASSERT_GE(files.size(), 4u);
  for (const auto& f : files) expect_unknown_keys_refused(f, scenario_reader());
}

TEST(ScenarioFiles, EveryNumberHasARangeAndNaNIsRefused) {
  for (const auto& f : scenario_files()) expect_every_number_has_a_range(f, scenario_reader());
}

// The times a run divides by or waits for refuse 0 (and so any non-positive value).
TEST(ScenarioFiles, PeriodsAndTimeConstantsRefuseZero) {
  struct Case {
    const char* file;
    std::vector<Step> steps;
    const char* name;
  };
  const std::vector<Case> cases{
      {"case1_horizontal", {{"scenario"}, {"duration_s"}}, "scenario.duration_s"},
      {"case1_horizontal", {{"scenario"}, {"settle_window_s"}}, "scenario.settle_window_s"},
      {"case1_horizontal", {{"reference"}, {"move_time_s"}}, "reference.move_time_s"},
      {"hold_pose", {{"scenario"}, {"duration_s"}}, "scenario.duration_s"},
      {"trench_pass", {{"reference"}, {"ramp_s"}}, "reference.ramp_s"},
      {"trench_pass", {{"reference"}, {"speed_m_s"}}, "reference.speed_m_s"},
      {"trench_pass", {{"soil"}, {"noise_time_constant_ms"}}, "soil.noise_time_constant_ms"},
  };
  for (const Case& c : cases) {
    const std::string file = std::string(EXC_SOURCE_DIR "/scenarios/") + c.file + ".toml";
    const toml::table doc = toml::parse(slurp(file), file);
    ASSERT_NE(at(doc, c.steps, 2), nullptr) << file << " has no " << c.name << " (update the test)";
    const auto problems = problems_of(scenario_reader(), with_value(doc, Place{c.steps, c.name}, 0.0));
    const std::string want = std::string(c.name) + " = 0 is out of range [";
    bool named = false;
    for (const auto& s : problems) named = named || s.rfind(want, 0) == 0;
    EXPECT_TRUE(named) << c.file << ": " << c.name << " = 0 not refused by name; problems:" << joined(problems);
  }
}

// ---- The start inside the bounds ----

const std::string& case1_text() {
  static const std::string t = slurp(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml");
  return t;
}

// Case 1 with the machine starting where the task-frame errors against the contour's start
// are eps = (n m, t m, phi rad).
struct OffContour {
  std::string text;
  exc::Vec3 q;
};
OffContour case1_starting_at(const exc::Vec3& eps) {
  const exc::Scenario on = exc::parse_scenario(case1_text(), "case1", machine());
  const exc::ExcavatorModel model(machine());
  const exc::ContourSample ref = on.controller.contour.at(0.0);
  const exc::Mat3 T = exc::task_transform(ref.theta);
  const exc::Vec3 r = ref.r - T.inverse() * eps;
  const auto q = model.inverse_kinematics(r);
  if (!q) {
    ADD_FAILURE() << "no pose gives eps = " << eps.transpose();
    return {case1_text(), on.controller.q_initial};
  }
  const exc::Vec3 back = exc::task_errors(T, ref.r, model.forward_kinematics(*q));
  EXPECT_LT((back - eps).norm(), 1e-9) << "the pose does not give the errors asked for";
  std::ostringstream s;
  s.precision(17);
  s << case1_text() << "\n[initial]\nq_deg = [" << (*q)[0] / kRadPerDeg << ", " << (*q)[1] / kRadPerDeg << ", " << (*q)[2] / kRadPerDeg
    << "]\n";
  return {s.str(), *q};
}

TEST(InfeasibleStart, IsRefusedAtLoadNamingTheBoundAndTheValues) {
  const OffContour c = case1_starting_at(exc::Vec3(0.025, 0.0, 0.0));  // b_n(0) = 20 mm
  std::vector<std::string> problems;
  try {
    exc::parse_scenario(c.text, "off.toml", machine());
    FAIL() << "a start 25 mm off the contour loaded";
  } catch (const exc::ConfigError& e) {
    problems = e.problems();
  }
  ASSERT_EQ(problems.size(), 1u) << joined(problems);
  const std::string& p = problems[0];
  const std::string head = "bounds.normal_mm[0] (b0): |eps_n(0)| = ";
  ASSERT_EQ(p.rfind(head, 0), 0u) << p;
  EXPECT_NEAR(std::stod(p.substr(head.size())), 25.0, 1e-3) << p;
  EXPECT_NE(p.find(" mm >= b_n(0) = 20 mm at initial.q_deg = ["), std::string::npos) << p;
  EXPECT_NE(p.find("'proposed'"), std::string::npos) << p;

  // Each channel names its own key and unit; all that are out are named at once.
  const OffContour all = case1_starting_at(exc::Vec3(-0.03, 0.07, 0.15));
  try {
    exc::parse_scenario(all.text, "off.toml", machine());
    FAIL() << "a start outside all three bounds loaded";
  } catch (const exc::ConfigError& e) {
    problems = e.problems();
  }
  ASSERT_EQ(problems.size(), 3u) << joined(problems);
  EXPECT_EQ(problems[0].rfind("bounds.normal_mm[0] (b0): |eps_n(0)| = 30", 0), 0u) << problems[0];
  EXPECT_EQ(problems[1].rfind("bounds.tangential_mm[0] (b0): |eps_t(0)| = 70", 0), 0u) << problems[1];
  EXPECT_NE(problems[1].find(">= b_t(0) = 50 mm"), std::string::npos) << problems[1];
  EXPECT_EQ(problems[2].rfind("bounds.orientation_rad[0] (b0): |eps_phi(0)| = 0.15", 0), 0u) << problems[2];
  EXPECT_NE(problems[2].find(" rad >= b_phi(0) = 0.1 rad"), std::string::npos) << problems[2];
}

// The check runs at load with the file's [controller].task_frame; --task-frame may switch it
// afterwards (resolve_scenario). At t = 0 both frames are the first leg's, so the verdict cannot
// change; were that ever not so, resolve_scenario would have to check the start again.
TEST(InfeasibleStart, TheTaskFrameOverrideCannotChangeTheVerdict) {
  int contours = 0;
  for (const auto& f : scenario_files()) {
    const exc::Scenario sc = exc::load_scenario(f, machine());
    if (!sc.controller.follows_contour()) continue;
    ++contours;
    const exc::ContourSample ref = sc.controller.contour.at(0.0);
    EXPECT_EQ(ref.theta, ref.frame_theta) << f;
  }
  EXPECT_GE(contours, 3);
}

// The controller node on its own: sensor and operator codecs around one ControllerNode.
struct Node {
  explicit Node(const exc::Scenario& s) : sc(s) {}
  exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  exc::Scenario sc;
  exc::ControllerNode node{machine(), dbc, sc.controller, 1e-3};
  exc::protocol::FrameCodec sensors{dbc}, operator_{dbc};

  void period(const exc::Vec3& q) {
    node.begin_cycle();
    for (int j = 0; j < 3; ++j) {
      exc::protocol::EncoderMsg e;
      e.position_counts = exc::encoder_rad_to_counts(q[j], machine().sensors);
      e.sync_cycle = node.cycle();
      exc::protocol::Frame f;
      ASSERT_TRUE(sensors.encode(j, e, f));
      node.on_frame(f);
    }
    exc::protocol::ValveStatusMsg v;
    v.sync_cycle = node.cycle();
    v.last_cmd_cycle = node.cycle() - 1;
    for (std::size_t i = 0; i < 3; ++i) {
      v.p_cap_counts[i] = static_cast<std::uint16_t>(exc::pressure_pa_to_counts(5e6, machine().sensors));
      v.p_rod_counts[i] = static_cast<std::uint16_t>(exc::pressure_pa_to_counts(3e6, machine().sensors));
    }
    exc::protocol::Frame f;
    ASSERT_TRUE(sensors.encode(v, f));
    node.on_frame(f);
    node.end_cycle();
  }
  // Ready at q, then the operator's arm request: what the node did with it.
  exc::ArmRefusal arm_at(const exc::Vec3& q) {
    for (int k = 0; k < 5; ++k) period(q);
    EXPECT_EQ(node.mode(), exc::NodeMode::kReady);
    exc::protocol::OperatorCmdMsg m;  // a heartbeat, then the arm (an edge)
    exc::protocol::Frame f;
    EXPECT_TRUE(operator_.encode(m, f));
    node.on_frame(f);
    m.request = 1;
    EXPECT_TRUE(operator_.encode(m, f));
    node.on_frame(f);
    period(q);
    EXPECT_EQ(node.mode() == exc::NodeMode::kArmed, node.last_refusal() == exc::ArmRefusal::kNone);
    return node.last_refusal();
  }
};

// Load-time refusal and the node's start agree, start by start and controller by controller:
// the loader refuses exactly the starts from which the armed node would not start the barrier
// law at once but first run the approach move to the contour's start (a scenario measures the
// law from its start). The proposed law has a barrier on all three errors, SMOC and ESOC on
// eps_n only (PD on eps_t and eps_phi, whose bounds are then metrics and do not stop a start).
TEST(InfeasibleStart, RefusedAtLoadExactlyWhereTheControllerRefusesToArm) {
  struct Start {
    exc::Vec3 eps;
    bool inside_n, inside_all;
  };
  const std::vector<Start> starts{
      {{0.0, 0.0, 0.0}, true, true},      {{0.015, 0.0, 0.0}, true, true},  {{-0.025, 0.0, 0.0}, false, false},
      {{0.0, 0.04, 0.0}, true, true},     {{0.0, -0.06, 0.0}, true, false}, {{0.0, 0.0, 0.05}, true, true},
      {{0.0, 0.0, -0.15}, true, false},   {{0.03, 0.07, 0.15}, false, false},
  };
  int refused_at_load = 0, loaded = 0;
  for (const char* controller : {"proposed", "smoc", "esoc"}) {
    const exc::Scenario on = exc::parse_scenario(case1_text(), "case1", machine(), controller);
    for (const Start& s : starts) {
      const OffContour c = case1_starting_at(s.eps);
      const bool expect_ok = std::string(controller) == "proposed" ? s.inside_all : s.inside_n;
      const auto problems = problems_of(
          [&](const std::string& t) { exc::parse_scenario(t, "off.toml", machine(), controller); }, c.text);
      const bool load_ok = problems.empty();
      EXPECT_EQ(load_ok, expect_ok) << controller << " eps = " << s.eps.transpose() << joined(problems);
      Node n(on);
      const exc::ArmRefusal r = n.arm_at(c.q);
      EXPECT_EQ(r, exc::ArmRefusal::kNone) << controller << " eps = " << s.eps.transpose() << ": arm refused";
      EXPECT_EQ(load_ok, !n.node.approaching())
          << controller << " eps = " << s.eps.transpose() << ": the loader and the controller disagree";
      (load_ok ? loaded : refused_at_load) += 1;
    }
  }
  EXPECT_GT(loaded, 0);
  EXPECT_GT(refused_at_load, 0);
}

}  // namespace

namespace {

// Safety settings checked together: each combination that would switch a protection off is
// refused with a message that names every key involved; the shipped file has none.
TEST(MachineFile, SafetyCombinationsThatSwitchAProtectionOffAreRefusedNamingTheKeys) {
  const std::string base = slurp(exc::default_machine_params_path());
  ASSERT_TRUE(problems_of(machine_reader(), base).empty());
  struct Edit {
    const char* from;
    const char* to;
    std::vector<const char*> keys;  // each must be named in one problem
  };
  const std::vector<Edit> edits = {
      {"input_timeout_periods = 3 ", "input_timeout_periods = 4 ",
       {"supervisor.input_timeout_periods", "valve_driver.command_timeout_periods"}},
      {"command_timeout_periods = 3 ", "command_timeout_periods = 4 ", {"valve_driver.command_timeout_periods"}},
      {"e2e_max_delta_counter = 3 ", "e2e_max_delta_counter = 7 ", {"supervisor.e2e_max_delta_counter"}},
      {"e2e_max_delta_counter = 3 ", "e2e_max_delta_counter = 3 \n", {}},  // the base again: loads
      {"e2e_max_errors = 20 ", "e2e_max_errors = 400 ", {"supervisor.e2e_max_errors", "supervisor.e2e_window_periods"}},
      {"overrun_max_periods = 25 ", "overrun_max_periods = 1000 ",
       {"supervisor.overrun_max_periods", "supervisor.overrun_window_periods"}},
      {"stall_max_periods = 3 ", "stall_max_periods = 9 ", {"supervisor.stall_max_periods", "valve_driver.command_timeout_periods"}},
      {"heartbeat_timeout_ms = 200.0 ", "heartbeat_timeout_ms = 60.0 ",
       {"operator.heartbeat_timeout_ms", "operator.heartbeat_period_ms"}},
      {"heartbeat_timeout_ms = 200.0 ", "heartbeat_timeout_ms = 5000.0 ", {"operator.heartbeat_timeout_ms"}},
  };
  for (const Edit& e : edits) {
    SCOPED_TRACE(e.to);
    std::string text = base;
    const auto at = text.find(e.from);
    ASSERT_NE(at, std::string::npos) << e.from;
    text.replace(at, std::string(e.from).size(), e.to);
    const auto p = problems_of(machine_reader(), text);
    if (e.keys.empty()) {
      EXPECT_TRUE(p.empty()) << joined(p);
      continue;
    }
    ASSERT_FALSE(p.empty());
    bool named = false;
    for (const auto& msg : p) {
      bool all = true;
      for (const char* k : e.keys) all = all && msg.find(k) != std::string::npos;
      named = named || all;
    }
    EXPECT_TRUE(named) << joined(p);
  }
}

}  // namespace

// ---- A contour's numbers: whole steps of the job messages ----

// The scenario's contour is built as a job sent over the bus is: a number with more decimals
// than the bus carries is refused by name, and a number the bus carries loads.
TEST(ScenarioFiles, AContourNumberFinerThanTheBusCarriesIsRefusedByName) {
  struct Case {
    const char* file;
    std::vector<Step> steps;
    const char* name;
    double fine, coarse;
  };
  const std::vector<Case> cases{
      {"case1_horizontal", {{"reference"}, {"travel_m"}}, "reference.travel_m", -0.800004, -0.80001},
      {"case1_horizontal", {{"reference"}, {"slope_deg"}}, "reference.slope_deg", 0.0005, 0.001},
      {"case1_horizontal", {{"reference"}, {"move_time_s"}}, "reference.move_time_s", 8.0001, 8.001},
      {"trench_pass", {{"reference"}, {"speed_m_s"}}, "reference.speed_m_s", 0.120004, 0.12001},
  };
  for (const Case& c : cases) {
    const std::string file = std::string(EXC_SOURCE_DIR "/scenarios/") + c.file + ".toml";
    const toml::table doc = toml::parse(slurp(file), file);
    ASSERT_NE(at(doc, c.steps, 2), nullptr) << file << " has no " << c.name << " (update the test)";
    const auto problems = problems_of(scenario_reader(), with_value(doc, Place{c.steps, c.name}, c.fine));
    bool named = false;
    for (const auto& s : problems) named = named || (s.rfind(c.name, 0) == 0 && s.find("bus's steps") != std::string::npos);
    EXPECT_TRUE(named) << c.file << ": " << c.name << " = " << c.fine << " not refused; problems:" << joined(problems);
    EXPECT_TRUE(problems_of(scenario_reader(), with_value(doc, Place{c.steps, c.name}, c.coarse)).empty())
        << c.name << " = " << c.coarse;
  }
}

// [timing]: the preset or the file's own 21 counts, a probability of at most 0.5, the valves'
// update every 1 to 50 periods; each mistake named.
TEST(ScenarioFiles, TimingIsThePresetOrTwentyOneCountsAndAProbability) {
  const std::string base = slurp(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml");
  auto with_timing = [&](const std::string& table) { return base + "\n[timing]\n" + table + "\n"; };
  const exc::Scenario bench = exc::parse_scenario(with_timing("actuation_delay = \"bench\""), "s.toml", machine());
  EXPECT_EQ(bench.timing.delay_weights, exc::plant::kBenchActuationDelayCounts);
  const exc::Scenario own = exc::parse_scenario(
      with_timing("actuation_delay = \"counts\"\nactuation_delay_counts = [0, 0, 0, 5, 5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, "
                  "0, 0, 0, 1]\nmissed_command_probability = 0.02"),
      "s.toml", machine());
  EXPECT_EQ(own.timing.delay_weights[3], 5.0);
  EXPECT_EQ(own.timing.delay_weights[20], 1.0);
  EXPECT_EQ(own.timing.missed_command_probability, 0.02);
  EXPECT_FALSE(exc::parse_scenario(base, "s.toml", machine()).timing.active()) << "no table: no perturbation";
  EXPECT_EQ(own.timing.valve_update_every_periods, 1u) << "every period unless said";
  const exc::Scenario held = exc::parse_scenario(with_timing("valve_update_every_periods = 5"), "s.toml", machine());
  EXPECT_EQ(held.timing.valve_update_every_periods, 5u);
  EXPECT_TRUE(held.timing.active());
  const std::vector<std::pair<std::string, std::string>> bad{
      {"actuation_delay = \"lognormal\"", "timing.actuation_delay"},
      {"actuation_delay = \"counts\"\nactuation_delay_counts = [1, 2]", "timing.actuation_delay_counts"},
      {"actuation_delay = \"counts\"\nactuation_delay_counts = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, "
       "0, 0]",
       "at least one count"},
      {"actuation_delay_counts = [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]",
       "only with actuation_delay = \"counts\""},
      {"missed_command_probability = 0.6", "timing.missed_command_probability"},
      {"missed_command_probability = nan", "timing.missed_command_probability"},
      {"jitter_us = 3", "timing.jitter_us"},
      {"valve_update_every_periods = 0", "timing.valve_update_every_periods"},
      {"valve_update_every_periods = 51", "timing.valve_update_every_periods"},
      {"valve_update_every_periods = 2.5", "timing.valve_update_every_periods"},
  };
  for (const auto& [table, expected] : bad) {
    const std::string problems = joined(problems_of(scenario_reader(), with_timing(table)));
    EXPECT_NE(problems.find(expected), std::string::npos) << table << " ->" << problems;
  }
}

namespace {

TEST(TuningFile, EveryTableRefusesAnUnknownKey) { expect_unknown_keys_refused(kTuningFile, tuning_reader()); }

TEST(TuningFile, EveryNumberHasARangeAndNaNIsRefused) {
  expect_every_number_has_a_range(kTuningFile, tuning_reader());
}

// The ECU's tuning names no contour and asks for the barrier fault; anything of a scenario is refused.
TEST(TuningFile, AnObserverIsOneOfTheTableAndEachNameSelectsItsOwn) {
  const std::string base = slurp(kTuningFile);
  const std::string key = "observer = \"preset\"";
  ASSERT_NE(base.find(key), std::string::npos);
  for (const auto& i : exc::kObserverChoices) {
    std::string text = base;
    text.replace(text.find(key), key.size(), "observer = \"" + std::string(i.name) + "\"");
    EXPECT_EQ(exc::parse_tuning(text, "tuning.toml").observer, i.choice) << i.name;
  }
  std::string bad = base;
  bad.replace(bad.find(key), key.size(), "observer = \"levant\"");
  const std::string problems = joined(problems_of(tuning_reader(), bad));
  EXPECT_NE(problems.find("controller.observer"), std::string::npos) << problems;
  EXPECT_NE(problems.find("smo_filtered"), std::string::npos) << "names the choices:" << problems;
}

TEST(TuningFile, TheShippedTuningRunsJobsAndAScenarioIsNoTuning) {
  const exc::ControllerConfig c = exc::load_tuning(kTuningFile);
  EXPECT_EQ(c.kind, exc::ControllerKind::kProposed);
  EXPECT_EQ(c.reference, exc::ReferenceKind::kJobs);
  EXPECT_TRUE(c.barrier_fault);
  const std::string case1 = EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml";
  const auto problems = problems_of(tuning_reader(), slurp(case1));
  for (const char* table : {"scenario", "reference", "disturbance"}) {
    const std::string want = std::string(table) + ": unknown key";
    EXPECT_NE(std::find(problems.begin(), problems.end(), want), problems.end())
        << "no \"" << want << "\" among:" << joined(problems);
  }
  const auto pd = problems_of([](const std::string& t) { exc::parse_tuning(t, "tuning.toml", "joint_pd"); }, slurp(kTuningFile));
  EXPECT_TRUE(std::any_of(pd.begin(), pd.end(), [](const std::string& p) { return p.find("cannot run jobs") != std::string::npos; }))
      << joined(pd);
}

// What the bench gives its controller: each contour scenario's tuning reads back as that
// scenario's controller settings, every number the same double.
TEST(TuningFile, EachScenariosTuningReadsBackAsItsControllerSettingsBitForBit) {
  int compared = 0;
  for (const auto& file : scenario_files()) {
    const exc::Scenario sc = exc::load_scenario(file, machine());
    if (!sc.job) continue;
    const exc::ControllerConfig t = exc::parse_tuning(exc::tuning_of_scenario(slurp(file), file), file);
    const exc::ControllerConfig& c = sc.controller;
    EXPECT_EQ(t.reference, exc::ReferenceKind::kJobs) << file;
    EXPECT_EQ(t.kind, c.kind) << file;
    EXPECT_EQ(t.task_frame, c.task_frame) << file;
    EXPECT_EQ(t.barrier_fault, c.barrier_fault) << file;
    EXPECT_EQ(t.observer_input, c.observer_input) << file;
    EXPECT_EQ(t.observer, c.observer) << file;
    const std::vector<std::pair<double, double>> numbers{
        {t.force_loop.gain, c.force_loop.gain},
        {t.force_loop.motion_compensation, c.force_loop.motion_compensation},
        {t.force_loop.rate_feedforward, c.force_loop.rate_feedforward},
        {t.force_loop.rate_filter_time_constant, c.force_loop.rate_filter_time_constant},
        {t.force_loop.integral_gain, c.force_loop.integral_gain},
        {t.pd.natural_frequency, c.pd.natural_frequency},
        {t.pd.damping_ratio, c.pd.damping_ratio},
        {t.velocity_filter, c.velocity_filter},
        {t.barrier_weight, c.barrier_weight},
        {t.barrier_clamp_fraction, c.barrier_clamp_fraction},
        {t.smo_output_filter, c.smo_output_filter},
        {t.smo_adaptive.min_cutoff_hz, c.smo_adaptive.min_cutoff_hz},
        {t.smo_adaptive.cutoff_slope, c.smo_adaptive.cutoff_slope},
        {t.smo_adaptive.rate_cutoff_hz, c.smo_adaptive.rate_cutoff_hz},
        {t.smo_adaptive_rate_filter, c.smo_adaptive_rate_filter},
        {t.super_twisting.disturbance_rate_bound, c.super_twisting.disturbance_rate_bound},
        {t.super_twisting.linear_bandwidth, c.super_twisting.linear_bandwidth}};
    for (std::size_t i = 0; i < numbers.size(); ++i) EXPECT_EQ(numbers[i].first, numbers[i].second) << file << " number " << i;
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(t.bounds[i].b0, c.bounds[i].b0) << file << " bound " << i;
      EXPECT_EQ(t.bounds[i].binf, c.bounds[i].binf) << file << " bound " << i;
      EXPECT_EQ(t.bounds[i].k, c.bounds[i].k) << file << " bound " << i;
    }
    ++compared;
  }
  EXPECT_GE(compared, 3);
}

}  // namespace
