// Fuzz target for the machine parameter file reader (machine_params/machine_params_toml.hpp:
// parse_machine_params from text; config/machine.toml is its seed, read live by the corpus test).
// Invariants, any violation aborts with the input shown:
//  - parse_machine_params loads, or throws ConfigError (nothing else): at least one problem, none
//    empty, what() "source: N problem(s)" and the problems;
//  - what loads keeps the reader's rules: values finite and in range, rod < bore, the pin-to-pin
//    range inside each cylinder's triangle, port relief above the main relief, tank below it, a
//    tip box with min < max; the model built from it has finite joint limits, lower < upper, and
//    finite kinematics in the middle of its range;
//  - text that loads loads the same values a second time (no hidden state).
#include <cstdint>
#include <cstring>
#include <string>

#include "tests/fuzz/config_checks.hpp"
#include "firmware/model/excavator_model.hpp"

namespace {

using namespace exc;
using namespace exc::fuzz;

constexpr const char* kSource = "fuzz_machine.toml";

bool same(const MachineParams& a, const MachineParams& b) {
  // Plain data of doubles, ints and arrays (no padding a parse writes): compare field by field
  // through the bytes of each member group.
  return std::memcmp(&a.gravity, &b.gravity, sizeof a.gravity) == 0 &&
         std::memcmp(a.links.data(), b.links.data(), sizeof a.links) == 0 &&
         std::memcmp(a.cylinders.data(), b.cylinders.data(), sizeof a.cylinders) == 0 &&
         std::memcmp(&a.valve, &b.valve, sizeof a.valve) == 0 && std::memcmp(&a.supply, &b.supply, sizeof a.supply) == 0 &&
         a.sensors.encoder_bits == b.sensors.encoder_bits && a.sensors.pressure_bits == b.sensors.pressure_bits &&
         std::memcmp(&a.limits, &b.limits, sizeof a.limits) == 0 && a.devices.encoder == b.devices.encoder;
}

void check_model(const MachineParams& p) {
  const ExcavatorModel model(p);
  const Vec3 lo = model.joint_lower_limits(), hi = model.joint_upper_limits();
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]) || !(lo[i] < hi[i]))
      config_fail("a machine that loads gives joint limits that are not finite with lower < upper");
  const Vec3 r = model.forward_kinematics(0.5 * (lo + hi));
  if (!r.allFinite()) config_fail("a machine that loads gives non-finite kinematics mid-range");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  g_config_input = {"fuzz_machine_params", text};
  MachineParams p;
  try {
    p = parse_machine_params(text, kSource);
  } catch (const ConfigError& e) {
    check_config_error(e, kSource);
    return 0;
  } catch (const std::exception& e) {
    config_fail(std::string("parse_machine_params threw something other than ConfigError: ") + e.what());
  }
  check_machine(p);
  check_model(p);
  if (!same(p, parse_machine_params(text, kSource))) config_fail("the same text loaded other values on the second try");
  return 0;
}
