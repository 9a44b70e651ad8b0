#pragma once
// A job: the contour to follow, as the bus carries it (JOB_HEADER + JOB_POINTS, docs/bus.md).
// Every number is a whole number of the DBC's steps (10 um, 1 ms, 0.001 deg), and the contour is
// built from steps / steps-per-unit: a correctly rounded division, so a scenario file's "2.35"
// and the bus's 235000 steps give the same double, and a job sent over the bus runs bit for bit
// like the same contour read from a file (the scenario loader builds its contour here too).
// No heap, no exceptions, no I/O.
#include <array>
#include <cstddef>
#include <cstdint>

#include "firmware/contouring/contour.hpp"
#include "firmware/contouring/contour_check.hpp"
#include "protocol/frame_codec.hpp"

namespace exc {

inline constexpr std::size_t kJobSlots = 16;                              // ContourSelect 1..16
inline constexpr std::size_t kMaxJobPoints = PathGeometry::kMaxWaypoints;  // a path's waypoints
inline constexpr std::size_t kJobPointFrames =
    (kMaxJobPoints + protocol::kJobPointsPerFrame - 1) / protocol::kJobPointsPerFrame;

enum class JobKind : std::uint8_t { kLine = 0, kPath = 1 };

using JobField = protocol::JobHeaderField;

// Steps per unit of each JOB_HEADER geometry signal: the inverse of its DBC factor (the node
// checks them against the DBC at start-up), in the units the scenario file writes (s, deg, m, m/s).
inline constexpr std::array<double, protocol::kJobHeaderFields> kJobStepsPerUnit = {
    1e3,  // StartTime, s
    1e3,  // BucketAngle, deg
    1e5,  // LineStartX, m
    1e5,  // LineStartY, m
    1e3,  // LineSlope, deg
    1e5,  // LineTravel, m
    1e3,  // LineMoveTime, s
    1e5,  // PathCornerRadius, m
    1e5,  // PathTransition, m
    1e5,  // PathSpeed, m/s
    1e3,  // PathRamp, s
};
inline constexpr double kJobPointStepsPerMetre = 1e5;  // JOB_POINTS Point*X, Point*Y

struct JobDefinition {
  std::uint8_t slot = 1;  // 1..kJobSlots
  JobKind kind = JobKind::kLine;
  std::uint8_t point_count = 0;  // a path's waypoints, 2..kMaxJobPoints; 0 for a line
  std::array<std::int32_t, protocol::kJobHeaderFields> steps{};  // indexed by JobField
  std::array<std::int32_t, 2 * kMaxJobPoints> points{};          // x1, y1, x2, y2, ... in steps

  std::int32_t& operator[](JobField f) noexcept { return steps[static_cast<std::size_t>(f)]; }
  std::int32_t operator[](JobField f) const noexcept { return steps[static_cast<std::size_t>(f)]; }
};

// Why a job was refused (JOB_ACK Result; 0 accepted). One table: names in job_result_name.
enum class JobResult : std::uint8_t {
  kAccepted = 0,
  kBadCrc,            // the DefinitionCrc does not match the definition received
  kWrongSequence,     // a JOB_POINTS frame of another job, or out of order (Detail: its Index)
  kIncomplete,        // the transfer did not finish within the timeout
  kBadValue,          // a number outside what the job kind allows (Detail: the JobField + 1, or 0)
  kBadGeometry,       // the path cannot be built (Detail: the PathBuildError x 256 + its waypoint or leg)
  kCornerTooTight,    // corner radius below 1 / limits.max_path_curvature
  kRampsDoNotFit,     // the path is shorter than speed x ramp
  kOutsideTipBox,     // a contour point outside the tip box (the checks of firmware/contouring/contour_check.hpp)
  kOutOfReach,        // a contour point out of reach
  kJointRange,        // a contour point outside a joint's range (Detail: the joint)
  kJointSpeed,        // a joint too fast along the path (Detail: the joint)
  kActiveJob,         // the slot holds the job the armed controller runs: not replaced while armed
  kBusy,              // another job is being checked
  kCount
};
const char* job_result_name(JobResult r) noexcept;  // "accepted", "bad_crc", ...
// The answer to a contour the check (firmware/contouring/contour_check.hpp) refused.
JobResult job_result_of(ContourProblem p) noexcept;

// CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, start and final XOR 0xFFFFFFFF, as
// zlib's crc32; "123456789" -> 0xCBF43926), continuing from `crc` (0 to start).
std::uint32_t crc32_ieee(const std::uint8_t* data, std::size_t len, std::uint32_t crc = 0) noexcept;
// The DefinitionCrc of JOB_HEADER: CRC-32 over slot, kind, point_count (a byte each), the
// header's steps in JobField order, then the points' steps (2 point_count of them), each as a
// 32-bit little-endian integer. Cost: 3 + 4 (11 + 2 n) bytes through the CRC.
std::uint32_t job_definition_crc(const JobDefinition& def) noexcept;

// The frames of a definition, the other way from JobAssembler (firmware/job/job_transfer.hpp):
// the header (with its DefinitionCrc), then points frame `index` 1..job_point_frames(def).
protocol::JobHeaderMsg job_header_of(const JobDefinition& def, std::uint8_t job_id) noexcept;
std::size_t job_point_frames(const JobDefinition& def) noexcept;
protocol::JobPointsMsg job_points_of(const JobDefinition& def, std::uint8_t job_id, std::uint8_t index) noexcept;

struct JobBuild {
  JobResult result = JobResult::kAccepted;
  std::uint16_t detail = 0;
  bool ok() const noexcept { return result == JobResult::kAccepted; }
};
// The contour of a definition: values outside what the scenario file allows are refused, a
// path's geometry is built (refused as the file would be), its corners checked against
// max_path_curvature (1/m) and its ramps against its length. Cost: a path geometry build
// (O(points)); no allocation.
JobBuild build_job_contour(const JobDefinition& def, double max_path_curvature, Contour& out) noexcept;

// A value in steps: true and `steps` set when v (in the field's unit) is a whole number of
// steps that the field holds (the scenario loader refuses other numbers).
bool to_job_steps(double v, double steps_per_unit, std::int32_t& steps) noexcept;

}  // namespace exc
