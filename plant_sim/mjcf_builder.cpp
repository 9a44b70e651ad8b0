#include "plant_sim/mjcf_builder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace exc::plant {

namespace {
std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string vec3(double x, double y, double z) { return num(x) + " " + num(y) + " " + num(z); }

// MuJoCo stack, in numbers (0.8 MB): 1500 times what a step of this model uses.
constexpr int kMjStackNumbers = 100000;
// Constraint rows: one per joint at its limit, so at most 3; more would be dropped with
// MuJoCo's warning mjWARN_CNSTRFULL (a test checks it never comes).
constexpr int kMjMaxConstraints = 8;
}  // namespace

std::array<double, 2> joint_range_from_stroke(const CylinderParams& c) {
  auto q_of = [&](double l) {
    const double cth = std::clamp((c.a * c.a + c.b * c.b - l * l) / (2.0 * c.a * c.b), -1.0, 1.0);
    return std::acos(cth) - c.offset();
  };
  return {q_of(c.retracted_length), q_of(c.extended_length())};
}

std::string build_mjcf(const MachineParams& p, const MjcfOptions& opt) {
  std::ostringstream x;
  x << "<mujoco model=\"excavator\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    // MuJoCo's automatic sizes make 13 MB of data for this model, zeroed at start-up (6 % of a
    // 10 s in-process run: perf). Its constraints are the three joint limits only (no
    // contacts), and a step uses under a hundred numbers of stack (maxuse_stack).
    << "  <size njmax=\"" << kMjMaxConstraints << "\" nconmax=\"1\" nstack=\"" << kMjStackNumbers << "\"/>\n"
    << "  <option timestep=\"" << num(opt.timestep) << "\" gravity=\"0 " << num(-p.gravity)
    << " 0\" integrator=\"Euler\">\n"
    // No energy flag (MuJoCo would compute the energy at every step): Plant::energy() does it
    // when asked.
    << "    <flag contact=\"disable\"/>\n"
    << "  </option>\n"
    << "  <worldbody>\n";
  // Attachment A of cylinder j sits on the proximal body, B on the distal one.
  auto site_a = [&](int j, double pivot_x) {
    const auto& c = p.cylinders[static_cast<std::size_t>(j)];
    return "<site name=\"" + std::string(kJointNames[static_cast<std::size_t>(j)]) + "_cyl_a\" pos=\"" +
           vec3(pivot_x + c.a * std::cos(c.angle_a), c.a * std::sin(c.angle_a), 0.0) + "\" size=\"0.01\"/>";
  };
  auto site_b = [&](int j) {
    const auto& c = p.cylinders[static_cast<std::size_t>(j)];
    return "<site name=\"" + std::string(kJointNames[static_cast<std::size_t>(j)]) + "_cyl_b\" pos=\"" +
           vec3(c.b * std::cos(c.angle_b), c.b * std::sin(c.angle_b), 0.0) + "\" size=\"0.01\"/>";
  };
  x << "    " << site_a(0, 0.0) << "\n";
  std::string indent = "    ";
  double pivot_x = 0.0;  // position of this body's joint in the parent frame
  for (int i = 0; i < kJoints; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const auto& L = p.links[ui];
    const auto range = joint_range_from_stroke(p.cylinders[ui]);
    x << indent << "<body name=\"" << kJointNames[ui] << "\" pos=\"" << vec3(pivot_x, 0, 0) << "\">\n";
    x << indent << "  <joint name=\"" << kJointNames[ui] << "\" type=\"hinge\" axis=\"0 0 1\" damping=\"0\" "
      << "armature=\"0\" limited=\"" << (opt.joint_limits ? "true" : "false") << "\" range=\"" << num(range[0])
      << " " << num(range[1]) << "\"/>\n";
    // Only Izz enters planar motion about z; the other two are set equal to it (a valid inertia).
    x << indent << "  <inertial pos=\"" << vec3(L.com[0], L.com[1], L.com[2]) << "\" mass=\"" << num(L.mass)
      << "\" diaginertia=\"" << vec3(L.izz, L.izz, L.izz) << "\"/>\n";
    x << indent << "  " << site_b(i) << "\n";
    if (i + 1 < kJoints) x << indent << "  " << site_a(i + 1, L.length) << "\n";
    if (i + 1 == kJoints)
      x << indent << "  <site name=\"tip\" pos=\"" << vec3(L.length, 0, 0) << "\" size=\"0.01\"/>\n";
    if (i + 1 == kJoints && p.plant_truth.payload_mass > 0.0) {  // soil: welded to the bucket (no joint)
      const PlantTruth& t = p.plant_truth;
      x << indent << "  <body name=\"payload\" pos=\"" << vec3(t.payload_com[0], t.payload_com[1], 0) << "\">"
        << "<inertial pos=\"0 0 0\" mass=\"" << num(t.payload_mass) << "\" diaginertia=\""
        << vec3(t.payload_izz, t.payload_izz, t.payload_izz) << "\"/></body>\n";
    }
    indent += "  ";
    pivot_x = L.length;
  }
  for (int i = kJoints - 1; i >= 0; --i) {
    indent.resize(indent.size() - 2);
    x << indent << "</body>\n";
  }
  x << "  </worldbody>\n  <tendon>\n";
  for (int i = 0; i < kJoints; ++i) {
    const std::string n = kJointNames[static_cast<std::size_t>(i)];
    x << "    <spatial name=\"" << n << "_cyl\"><site site=\"" << n << "_cyl_a\"/><site site=\"" << n
      << "_cyl_b\"/></spatial>\n";
  }
  x << "  </tendon>\n</mujoco>\n";
  return x.str();
}

}  // namespace exc::plant
