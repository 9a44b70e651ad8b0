// The machine file: loads, every number has a provenance, bad files are refused naming the key.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "machine_params/machine_params_toml.hpp"

namespace {

std::string default_text() {
  std::ifstream f(exc::default_machine_params_path());
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Parses `text` and returns the problems reported (empty when it loads).
std::vector<std::string> problems_of(const std::string& text) {
  try {
    exc::parse_machine_params(text, "test.toml");
  } catch (const exc::ConfigError& e) {
    return e.problems();
  }
  return {};
}

bool any_contains(const std::vector<std::string>& v, const std::string& needle) {
  for (const auto& s : v)
    if (s.find(needle) != std::string::npos) return true;
  return false;
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

TEST(MachineParams, DefaultFileLoadsWithTable1AsPrinted) {
  const auto p = exc::load_machine_params(exc::default_machine_params_path());
  EXPECT_DOUBLE_EQ(p.links[0].mass, 36.863);
  EXPECT_DOUBLE_EQ(p.links[1].mass, 13.138);
  EXPECT_DOUBLE_EQ(p.links[2].mass, 9.008);
  EXPECT_DOUBLE_EQ(p.links[0].izz, 7306759.708e-6);
  EXPECT_DOUBLE_EQ(p.links[2].com[1], 154.244e-3);
  EXPECT_DOUBLE_EQ(p.links[1].length, 0.851);
  EXPECT_NEAR(p.cylinders[0].area_cap(), 1.2566e-3, 1e-7);
  EXPECT_NEAR(p.valve.kv(), 20e-3 / 60 / std::sqrt(35e5), 1e-15);
}

TEST(MachineParams, EveryNumberHasAProvenance) {
  std::istringstream in(default_text());
  std::string line;
  int n = 0, lineno = 0;
  const std::regex assignment(R"(^\s*[A-Za-z_][A-Za-z0-9_]*\s*=)");
  const std::regex provenance(R"(#\s*(paper|source|estimate|design):)");
  while (std::getline(in, line)) {
    ++lineno;
    if (!std::regex_search(line, assignment)) continue;
    ++n;
    EXPECT_TRUE(std::regex_search(line, provenance)) << "line " << lineno << " has no provenance: " << line;
  }
  EXPECT_GT(n, 60);
}

TEST(MachineParams, MissingKeyIsNamed) {
  const auto p = problems_of(replace(default_text(), "mass_kg = 13.138", ""));
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0], "links.arm.mass_kg: missing");
}

TEST(MachineParams, UnknownKeyIsNamed) {
  const auto p = problems_of(replace(default_text(), "[valve]\n", "[valve]\nspool_tau = 3\n"));
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0], "valve.spool_tau: unknown key");
  EXPECT_TRUE(any_contains(problems_of(default_text() + "\n[extra]\nx = 1\n"), "extra: unknown key"));
}

TEST(MachineParams, OutOfRangeKeyIsNamed) {
  const auto p = problems_of(replace(default_text(), "mass_kg = 9.008", "mass_kg = -9.008"));
  ASSERT_EQ(p.size(), 1u);
  EXPECT_TRUE(p[0].starts_with("links.bucket.mass_kg = -9.008 is out of range")) << p[0];
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "encoder_bits = 17", "encoder_bits = 40")),
                           "sensors.encoder_bits = 40 is out of range"));
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "com_mm = [336.525, 65.798, -0.000]",
                                               "com_mm = [336.525, 1e9, -0.000]")),
                           "links.arm.com_mm[1]"));
}

// [devices]: each joint's encoder profile; native where the file says nothing (the table is
// optional), and a profile the controller does not know is refused by name.
TEST(MachineParams, DevicesNameEachJointsEncoderProfile) {
  const exc::MachineParams native = exc::parse_machine_params(default_text(), "machine.toml");
  for (auto e : native.devices.encoder) EXPECT_EQ(e, exc::EncoderProfile::kNative);
  EXPECT_FALSE(native.devices.any_canopen());
  const exc::MachineParams mixed = exc::parse_machine_params(
      replace(default_text(), "arm_encoder = \"native\"", "arm_encoder = \"canopen_cia406\""), "machine.toml");
  EXPECT_EQ(mixed.devices.encoder[0], exc::EncoderProfile::kNative);
  EXPECT_EQ(mixed.devices.encoder[1], exc::EncoderProfile::kCanopenCia406);
  EXPECT_TRUE(mixed.devices.any_canopen());
  EXPECT_EQ(mixed.devices.srdo_joints(), (std::array<bool, 3>{false, false, false}));
  const exc::MachineParams safety = exc::parse_machine_params(
      replace(default_text(), "bucket_encoder = \"native\"", "bucket_encoder = \"canopen_cia406_srdo\""), "machine.toml");
  EXPECT_EQ(safety.devices.encoder[2], exc::EncoderProfile::kCanopenCia406Srdo);
  EXPECT_EQ(safety.devices.canopen_joints(), (std::array<bool, 3>{false, false, true}));
  EXPECT_EQ(safety.devices.srdo_joints(), (std::array<bool, 3>{false, false, true}));
  EXPECT_STREQ(exc::encoder_profile_name(safety.devices.encoder[2]), "canopen_cia406_srdo");
  std::string without = default_text();
  const auto at = without.find("[devices]");
  ASSERT_NE(at, std::string::npos);
  without.erase(at, without.find("\n\n", at) - at);
  EXPECT_FALSE(exc::parse_machine_params(without, "machine.toml").devices.any_canopen());
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "boom_encoder = \"native\"", "boom_encoder = \"cia406\"")),
                           "devices.boom_encoder"));
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "boom_encoder = \"native\"", "boom_sensor = \"native\"")),
                           "devices.boom_sensor"));
}

TEST(MachineParams, WrongTypeIsNamed) {
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "bore_mm = 32.0", "bore_mm = \"32\"")),
                           "cylinders.bucket.bore_mm: expected a number, got a string"));
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "encoder_bits = 17", "encoder_bits = 17.5")),
                           "sensors.encoder_bits: expected an integer"));
}

TEST(MachineParams, InconsistentGeometryIsRefused) {
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "rod_mm = 20.0", "rod_mm = 40.0")),
                           "cylinders.bucket.rod_mm must be smaller than bore_mm"));
  // A stroke longer than the triangle allows.
  EXPECT_TRUE(any_contains(problems_of(replace(default_text(), "stroke_m = 0.31", "stroke_m = 0.60")),
                           "cylinders.boom.retracted_length_m/stroke_m"));
}

TEST(MachineParams, SyntaxErrorNamesTheLine) {
  const auto p = problems_of("[environment]\ngravity_m_s2 = = 9.81\n");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_TRUE(p[0].find("line 2") != std::string::npos) << p[0];
}

TEST(MachineParams, AllProblemsReportedAtOnce) {
  std::string t = replace(default_text(), "mass_kg = 13.138", "");
  t = replace(t, "tank_pressure_MPa = 0.2", "tank_pressure_MPa = 7.0");
  const auto p = problems_of(t);
  EXPECT_GE(p.size(), 2u);
  EXPECT_TRUE(any_contains(p, "links.arm.mass_kg: missing"));
  EXPECT_TRUE(any_contains(p, "supply.tank_pressure_MPa = 7 is out of range"));
}

TEST(MachineParams, MissingFileIsAClearError) {
  try {
    exc::load_machine_params("/nonexistent/machine.toml");
    FAIL();
  } catch (const exc::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
