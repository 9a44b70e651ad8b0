#include "firmware/job/job_definition.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include "firmware/model/types.hpp"
#include "machine_params/machine_params.hpp"

namespace exc {

namespace {

// The scenario file's degrees to radians, the same constant (sim/scenario/scenario.cpp).

constexpr std::array<const char*, static_cast<std::size_t>(JobResult::kCount)> kJobResultNames = {
    "accepted",       "bad_crc",      "wrong_sequence", "incomplete",  "bad_value",   "bad_geometry", "corner_too_tight",
    "ramps_do_not_fit", "outside_tip_box", "out_of_reach", "joint_range", "joint_speed", "active_job",   "busy"};

constexpr std::array<std::uint32_t, 256> kCrc32Table = [] {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int b = 0; b < 8; ++b) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    t[i] = c;
  }
  return t;
}();

// The allowed range of each header value, in its unit: the scenario file's (sim/scenario).
struct Range {
  double lo, hi;
};
constexpr std::array<Range, protocol::kJobHeaderFields> kLineRanges = {{
    {0.0, 3600.0},    // StartTime
    {-360.0, 360.0},  // BucketAngle
    {-10.0, 10.0},    // LineStartX
    {-10.0, 10.0},    // LineStartY
    {-90.0, 90.0},    // LineSlope
    {-10.0, 10.0},    // LineTravel
    {0.01, 3600.0},   // LineMoveTime
    {0.0, 0.0},       // PathCornerRadius: unused, 0
    {0.0, 0.0},       // PathTransition
    {0.0, 0.0},       // PathSpeed
    {0.0, 0.0},       // PathRamp
}};
constexpr std::array<Range, protocol::kJobHeaderFields> kPathRanges = {{
    {0.0, 3600.0},    // StartTime
    {-360.0, 360.0},  // BucketAngle
    {0.0, 0.0},       // LineStartX: unused, 0
    {0.0, 0.0},       // LineStartY
    {0.0, 0.0},       // LineSlope
    {0.0, 0.0},       // LineTravel
    {0.0, 0.0},       // LineMoveTime
    {1e-3, 100.0},    // PathCornerRadius
    {0.0, 100.0},     // PathTransition
    {1e-3, 2.0},      // PathSpeed
    {0.01, 3600.0},   // PathRamp
}};
constexpr Range kPointRange{-10.0, 10.0};

double value(const JobDefinition& d, JobField f) noexcept {
  return static_cast<double>(d[f]) / kJobStepsPerUnit[static_cast<std::size_t>(f)];
}
bool inside(double v, Range r) noexcept { return v >= r.lo && v <= r.hi; }

void put_le32(std::uint8_t* p, std::int32_t v) noexcept {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(u >> (8 * i));
}

JobBuild refuse(JobResult r, std::size_t detail = 0) noexcept { return {r, static_cast<std::uint16_t>(detail)}; }

}  // namespace

const char* job_result_name(JobResult r) noexcept {
  const auto i = static_cast<std::size_t>(r);
  return i < kJobResultNames.size() ? kJobResultNames[i] : "unknown";
}

JobResult job_result_of(ContourProblem p) noexcept {
  switch (p) {
    case ContourProblem::kNone: return JobResult::kAccepted;
    case ContourProblem::kOutsideTipBox: return JobResult::kOutsideTipBox;
    case ContourProblem::kOutOfReach: return JobResult::kOutOfReach;
    case ContourProblem::kJointRange: return JobResult::kJointRange;
    case ContourProblem::kJointSpeed: return JobResult::kJointSpeed;
  }
  return JobResult::kBadValue;
}

std::uint32_t crc32_ieee(const std::uint8_t* data, std::size_t len, std::uint32_t crc) noexcept {
  crc = ~crc;
  for (std::size_t i = 0; i < len; ++i) crc = (crc >> 8) ^ kCrc32Table[(crc ^ data[i]) & 0xFFu];
  return ~crc;
}

std::uint32_t job_definition_crc(const JobDefinition& def) noexcept {
  std::uint8_t head[3] = {def.slot, static_cast<std::uint8_t>(def.kind), def.point_count};
  std::uint32_t crc = crc32_ieee(head, sizeof head);
  std::uint8_t word[4];
  for (const std::int32_t s : def.steps) {
    put_le32(word, s);
    crc = crc32_ieee(word, sizeof word, crc);
  }
  const std::size_t n = def.point_count <= kMaxJobPoints ? def.point_count : kMaxJobPoints;
  for (std::size_t i = 0; i < 2 * n; ++i) {
    put_le32(word, def.points[i]);
    crc = crc32_ieee(word, sizeof word, crc);
  }
  return crc;
}

protocol::JobHeaderMsg job_header_of(const JobDefinition& def, std::uint8_t job_id) noexcept {
  protocol::JobHeaderMsg h;
  h.job_id = job_id;
  h.slot = def.slot;
  h.kind = static_cast<std::uint8_t>(def.kind);
  h.point_count = def.point_count;
  h.definition_crc = job_definition_crc(def);
  h.steps = def.steps;
  return h;
}

std::size_t job_point_frames(const JobDefinition& def) noexcept {
  return (def.point_count + protocol::kJobPointsPerFrame - 1) / protocol::kJobPointsPerFrame;
}

protocol::JobPointsMsg job_points_of(const JobDefinition& def, std::uint8_t job_id, std::uint8_t index) noexcept {
  protocol::JobPointsMsg m;
  m.job_id = job_id;
  m.index = index;
  const std::size_t first = (static_cast<std::size_t>(index) - 1) * protocol::kJobPointsPerFrame;
  for (std::size_t k = 0; k < protocol::kJobPointsPerFrame && first + k < def.point_count && first + k < kMaxJobPoints; ++k) {
    m.steps[2 * k] = def.points[2 * (first + k)];
    m.steps[2 * k + 1] = def.points[2 * (first + k) + 1];
  }
  return m;
}

bool to_job_steps(double v, double steps_per_unit, std::int32_t& steps) noexcept {
  const double x = v * steps_per_unit;
  if (!std::isfinite(x) || std::abs(x) > static_cast<double>(std::numeric_limits<std::int32_t>::max())) return false;
  const auto s = static_cast<std::int32_t>(std::llround(x));
  if (static_cast<double>(s) / steps_per_unit != v) return false;  // more decimals than the bus carries
  steps = s;
  return true;
}

JobBuild build_job_contour(const JobDefinition& def, double max_path_curvature, Contour& out) noexcept {
  const bool path = def.kind == JobKind::kPath;
  if (def.kind != JobKind::kLine && !path) return refuse(JobResult::kBadValue);
  if (def.slot < 1 || def.slot > kJobSlots) return refuse(JobResult::kBadValue);
  const auto& ranges = path ? kPathRanges : kLineRanges;
  for (std::size_t i = 0; i < ranges.size(); ++i)
    if (!inside(value(def, static_cast<JobField>(i)), ranges[i])) return refuse(JobResult::kBadValue, i + 1);
  const double t0 = value(def, JobField::kStartTime), phi = value(def, JobField::kBucketAngle) * kRadPerDeg;
  if (!path) {
    if (def.point_count != 0) return refuse(JobResult::kBadValue);
    LineContour c;
    c.start = Vec2(value(def, JobField::kLineStartX), value(def, JobField::kLineStartY));
    c.theta = value(def, JobField::kLineSlope) * kRadPerDeg;
    c.travel = value(def, JobField::kLineTravel);
    c.t0 = t0;
    c.duration = value(def, JobField::kLineMoveTime);
    c.phi = phi;
    out = Contour(c);
    return {};
  }
  if (def.point_count < 2 || def.point_count > kMaxJobPoints) return refuse(JobResult::kBadValue);
  std::array<Vec2, kMaxJobPoints> w;
  for (std::size_t i = 0; i < def.point_count; ++i) {
    w[i] = Vec2(static_cast<double>(def.points[2 * i]) / kJobPointStepsPerMetre,
                static_cast<double>(def.points[2 * i + 1]) / kJobPointStepsPerMetre);
    if (!inside(w[i].x(), kPointRange) || !inside(w[i].y(), kPointRange)) return refuse(JobResult::kBadValue, 0);
  }
  out = Contour();
  out.kind = ContourKind::kPath;
  PathContour& c = out.path;
  const double radius = value(def, JobField::kPathCornerRadius);
  const PathBuildResult b = c.geometry.build(w.data(), def.point_count, radius, value(def, JobField::kPathTransition));
  // Detail: the build error in the high byte, its waypoint or leg in the low one.
  if (!b.ok()) return refuse(JobResult::kBadGeometry, (static_cast<std::size_t>(b.error) << 8) | (b.index & 0xFFu));
  if (1.0 / radius > max_path_curvature) return refuse(JobResult::kCornerTooTight);
  c.profile.speed = value(def, JobField::kPathSpeed);
  c.profile.ramp = value(def, JobField::kPathRamp);
  c.profile.t0 = t0;
  c.profile.length = c.geometry.length();
  c.phi = phi;
  if (!c.profile.valid()) return refuse(JobResult::kRampsDoNotFit);
  return {};
}

}  // namespace exc
