// Jobs sent at run time (firmware/job/): the definition through the codec and the assembler and
// back, its CRC-32 against the catalogue value, each way a transfer is refused, and the contour a
// definition builds against the one the scenario loader reads from the same numbers in a file.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "firmware/job/job_definition.hpp"
#include "firmware/job/job_transfer.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "sim/scenario/scenario.hpp"
#include "tests/support/dbc_value_table.hpp"

namespace {

using exc::JobDefinition;
using exc::JobField;
using exc::JobKind;
using exc::JobResult;

const exc::MachineParams& machine() {
  static const exc::MachineParams m = exc::load_machine_params(exc::default_machine_params_path());
  return m;
}
const exc::protocol::Dbc& dbc() {
  static const exc::protocol::Dbc d = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  return d;
}

std::int32_t steps(double v, JobField f) {
  std::int32_t s = 0;
  EXPECT_TRUE(exc::to_job_steps(v, exc::kJobStepsPerUnit[static_cast<std::size_t>(f)], s)) << v;
  return s;
}

// Case 1's line, as scenarios/case1_horizontal.toml writes it.
JobDefinition case1_line() {
  JobDefinition d;
  d.slot = 3;
  d.kind = JobKind::kLine;
  d[JobField::kStartTime] = steps(0.0, JobField::kStartTime);
  d[JobField::kBucketAngle] = steps(-100.0, JobField::kBucketAngle);
  d[JobField::kLineStartX] = steps(2.3, JobField::kLineStartX);
  d[JobField::kLineStartY] = steps(-0.4, JobField::kLineStartY);
  d[JobField::kLineSlope] = steps(0.0, JobField::kLineSlope);
  d[JobField::kLineTravel] = steps(-0.8, JobField::kLineTravel);
  d[JobField::kLineMoveTime] = steps(8.0, JobField::kLineMoveTime);
  return d;
}

// A path of n waypoints on a zigzag (0.3 m apart in x, 0.2 m in y), corner radius 0.1 m.
JobDefinition zigzag(std::size_t n) {
  JobDefinition d;
  d.slot = 16;
  d.kind = JobKind::kPath;
  d.point_count = static_cast<std::uint8_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    d.points[2 * i] = 240000 - 30000 * static_cast<std::int32_t>(i);  // steps of 10 um
    d.points[2 * i + 1] = i % 2 ? -45000 : -25000;
  }
  d[JobField::kStartTime] = steps(0.5, JobField::kStartTime);
  d[JobField::kBucketAngle] = steps(-100.0, JobField::kBucketAngle);
  d[JobField::kPathCornerRadius] = steps(0.1, JobField::kPathCornerRadius);
  d[JobField::kPathTransition] = steps(0.0, JobField::kPathTransition);
  d[JobField::kPathSpeed] = steps(0.05, JobField::kPathSpeed);
  d[JobField::kPathRamp] = steps(0.2, JobField::kPathRamp);
  return d;
}

// Sends a definition through an encoding codec into a decoding one and the assembler; returns
// the assembler's result.
exc::JobTransferResult transfer(const JobDefinition& d, std::uint8_t id = 7) {
  exc::protocol::FrameCodec tx(dbc()), rx(dbc());
  exc::JobAssembler a(100);
  exc::protocol::Frame f;
  exc::protocol::Decoded out;
  EXPECT_TRUE(tx.encode(exc::job_header_of(d, id), f));
  EXPECT_EQ(rx.decode(f, out), exc::protocol::Reject::kNone);
  a.on_header(out.job_header, 10);
  for (std::size_t i = 1; i <= exc::job_point_frames(d); ++i) {
    EXPECT_TRUE(tx.encode(exc::job_points_of(d, id, static_cast<std::uint8_t>(i)), f));
    EXPECT_EQ(rx.decode(f, out), exc::protocol::Reject::kNone);
    a.on_points(out.job_points);
  }
  EXPECT_TRUE(a.has_result());
  return a.result();
}

// Two contours give the same samples, bit for bit, from t0 to t1 every dt seconds.
void expect_same_samples(const exc::Contour& a, const exc::Contour& b, double t0, double t1, double dt) {
  for (double t = t0; t <= t1; t += dt) {
    const exc::ContourSample x = a.at(t), y = b.at(t);
    ASSERT_EQ(x.r, y.r) << t;
    ASSERT_EQ(x.r_dot, y.r_dot) << t;
    ASSERT_EQ(x.r_ddot, y.r_ddot) << t;
    ASSERT_EQ(x.theta, y.theta) << t;
    ASSERT_EQ(x.theta_dot, y.theta_dot) << t;
    ASSERT_EQ(x.theta_ddot, y.theta_ddot) << t;
  }
}

void expect_same(const JobDefinition& a, const JobDefinition& b) {
  EXPECT_EQ(a.slot, b.slot);
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.point_count, b.point_count);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.points, b.points);
}

TEST(JobCrc, Crc32MatchesTheCatalogueCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(exc::crc32_ieee(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0xCBF43926u);
  // Continued in two parts gives the same.
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(exc::crc32_ieee(p + 4, 5, exc::crc32_ieee(p, 4)), 0xCBF43926u);
}

TEST(JobCrc, TheDefinitionCrcCoversTheDocumentedBytes) {
  const JobDefinition d = zigzag(5);
  std::vector<std::uint8_t> bytes = {d.slot, static_cast<std::uint8_t>(d.kind), d.point_count};
  auto put = [&](std::int32_t v) {
    for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * i)));
  };
  for (std::int32_t s : d.steps) put(s);
  for (std::size_t i = 0; i < 10; ++i) put(d.points[i]);
  EXPECT_EQ(exc::job_definition_crc(d), exc::crc32_ieee(bytes.data(), bytes.size()));
  JobDefinition e = d;
  e.points[9] += 1;  // one step of the last point's y
  EXPECT_NE(exc::job_definition_crc(e), exc::job_definition_crc(d));
  e = d;
  e.points[10] = 12345;  // beyond point_count: not part of the definition
  EXPECT_EQ(exc::job_definition_crc(e), exc::job_definition_crc(d));
}

TEST(JobTransfer, ALineAndAPathOfEveryLengthRoundTripThroughTheCodec) {
  const exc::JobTransferResult line = transfer(case1_line());
  EXPECT_EQ(line.result, JobResult::kAccepted);
  expect_same(line.definition, case1_line());
  for (std::size_t n = 2; n <= exc::kMaxJobPoints; ++n) {
    const exc::JobTransferResult r = transfer(zigzag(n));
    EXPECT_EQ(r.result, JobResult::kAccepted) << n << " points";
    expect_same(r.definition, zigzag(n));
  }
  // The decoded physical values are the steps times the DBC's factor.
  exc::protocol::FrameCodec tx(dbc()), rx(dbc());
  exc::protocol::Frame f;
  exc::protocol::Decoded out;
  ASSERT_TRUE(tx.encode(exc::job_header_of(case1_line(), 1), f));
  ASSERT_EQ(rx.decode(f, out), exc::protocol::Reject::kNone);
  EXPECT_NEAR(out.job_header.value[static_cast<std::size_t>(JobField::kLineStartX)], 2.3, 1e-12);
  EXPECT_NEAR(out.job_header.value[static_cast<std::size_t>(JobField::kBucketAngle)], -100.0, 1e-9);
}

TEST(JobTransfer, TheDbcsFactorsAreTheStepsPerUnit) {
  const exc::protocol::MessageDef* h = nullptr;
  for (const auto& m : dbc().messages)
    if (m.name == "JOB_HEADER") h = &m;
  ASSERT_NE(h, nullptr);
  for (std::size_t i = 0; i < exc::protocol::kJobHeaderFields; ++i) {
    const char* name = exc::protocol::kJobHeaderSignals[i];
    const auto* s = h->find(name);
    ASSERT_NE(s, nullptr) << name;
    EXPECT_DOUBLE_EQ(1.0 / s->factor, exc::kJobStepsPerUnit[i]) << name;
  }
}

TEST(JobTransfer, EachBrokenTransferIsRefusedWithItsReason) {
  const JobDefinition d = zigzag(9);  // 3 points frames
  exc::protocol::FrameCodec tx(dbc());
  auto header = exc::job_header_of(d, 4);
  {
    exc::JobAssembler a(50);
    auto bad = header;
    bad.definition_crc ^= 1u;
    a.on_header(bad, 0);
    for (std::uint8_t i = 1; i <= 3; ++i) a.on_points(exc::job_points_of(d, 4, i));
    ASSERT_TRUE(a.has_result());
    EXPECT_EQ(a.result().result, JobResult::kBadCrc);
  }
  {
    exc::JobAssembler a(50);
    a.on_header(header, 0);
    a.on_points(exc::job_points_of(d, 4, 1));
    a.on_points(exc::job_points_of(d, 4, 3));  // frame 2 lost
    ASSERT_TRUE(a.has_result());
    EXPECT_EQ(a.result().result, JobResult::kWrongSequence);
    EXPECT_EQ(a.result().detail, 3);
  }
  {
    exc::JobAssembler a(50);
    a.on_header(header, 0);
    a.on_points(exc::job_points_of(d, 5, 1));  // another job's frame
    EXPECT_EQ(a.result().result, JobResult::kWrongSequence);
  }
  {
    exc::JobAssembler a(50);
    a.on_header(header, 100);
    a.on_points(exc::job_points_of(d, 4, 1));
    a.tick(149);
    EXPECT_FALSE(a.has_result());
    a.tick(150);  // 50 periods after the header
    ASSERT_TRUE(a.has_result());
    EXPECT_EQ(a.result().result, JobResult::kIncomplete);
    EXPECT_EQ(a.result().detail, 2);  // the frame it waited for
    a.take();
    a.on_points(exc::job_points_of(d, 4, 2));  // too late: belongs to nothing
    EXPECT_FALSE(a.has_result());
  }
  {
    exc::JobAssembler a(50);  // a new header drops an unfinished transfer
    a.on_header(header, 0);
    a.on_header(exc::job_header_of(case1_line(), 9), 1);
    ASSERT_TRUE(a.has_result());
    EXPECT_EQ(a.result().job_id, 9);
    EXPECT_EQ(a.result().result, JobResult::kAccepted);
  }
}

TEST(JobContour, BuildRefusesWhatTheScenarioFileWould) {
  exc::Contour c;
  const double kmax = machine().limits.max_path_curvature;
  EXPECT_TRUE(exc::build_job_contour(case1_line(), kmax, c).ok());
  JobDefinition d = case1_line();
  d[JobField::kLineMoveTime] = 0;  // below 0.01 s
  auto b = exc::build_job_contour(d, kmax, c);
  EXPECT_EQ(b.result, JobResult::kBadValue);
  EXPECT_EQ(b.detail, static_cast<int>(JobField::kLineMoveTime) + 1);
  d = zigzag(4);
  d.points[2] = d.points[0];
  d.points[3] = d.points[1];  // two waypoints on one spot
  b = exc::build_job_contour(d, kmax, c);
  EXPECT_EQ(b.result, JobResult::kBadGeometry);
  EXPECT_EQ(b.detail >> 8, static_cast<int>(exc::PathBuildError::kZeroLeg));
  EXPECT_EQ(b.detail & 0xFF, 0);  // leg 0: waypoints 0 and 1 coincide
  d = zigzag(4);
  d[JobField::kPathCornerRadius] = steps(0.09, JobField::kPathCornerRadius);  // below 1 / kmax = 0.1 m
  ASSERT_EQ(kmax, 10.0);
  EXPECT_EQ(exc::build_job_contour(d, kmax, c).result, JobResult::kCornerTooTight);
  d = zigzag(3);
  d[JobField::kPathRamp] = steps(100.0, JobField::kPathRamp);  // speed x ramp = 5 m
  EXPECT_EQ(exc::build_job_contour(d, kmax, c).result, JobResult::kRampsDoNotFit);
  std::int32_t s = 0;
  EXPECT_FALSE(exc::to_job_steps(2.345678, 1e5, s));
  EXPECT_FALSE(exc::to_job_steps(std::nan(""), 1e5, s));
  EXPECT_TRUE(exc::to_job_steps(2.35, 1e5, s));
  EXPECT_EQ(s, 235000);
}

// The contour built from the bus's steps and the one the scenario loader reads from the file:
// every sample bit for bit (the loader parses "2.3"; the job divides 230000 by 1e5).
TEST(JobContour, EqualsTheScenarioFilesContourBitForBit) {
  const exc::Scenario sc = exc::load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", machine(), "");
  exc::Contour c;
  ASSERT_TRUE(exc::build_job_contour(case1_line(), machine().limits.max_path_curvature, c).ok());
  expect_same_samples(c, sc.controller.contour, -0.5, 9.0, 0.0137);
}

}  // namespace

namespace {

// Every scenario file's contour, sent over the bus as its job and rebuilt on the other side,
// gives the loader's contour sample for sample, bit for bit.
TEST(JobContour, EveryScenarioContourSurvivesTheBusBitForBit) {
  for (const char* name : {"case1_horizontal", "case2_slope45", "trench_pass"}) {
    SCOPED_TRACE(name);
    const exc::Scenario sc =
        exc::load_scenario(std::string(EXC_SOURCE_DIR "/scenarios/") + name + ".toml", machine(), "");
    ASSERT_TRUE(sc.job.has_value());
    const exc::JobTransferResult r = transfer(*sc.job, 42);
    ASSERT_EQ(r.result, JobResult::kAccepted);
    exc::Contour c;
    ASSERT_TRUE(exc::build_job_contour(r.definition, machine().limits.max_path_curvature, c).ok());
    expect_same_samples(c, sc.controller.contour, 0.0, sc.controller.contour.motion_end() + 1.0, 0.0071);
  }
}

}  // namespace

namespace {

// JOB_ACK's Result names in the DBC (what canmatrix and the log tools print) are the firmware's.
TEST(JobResults, TheDbcsValueTableIsTheFirmwaresNames) {
  const auto values = exc::test::dbc_value_table("JOB_ACK", "Result");
  ASSERT_EQ(values.size(), static_cast<std::size_t>(JobResult::kCount));
  for (const auto& [v, name] : values) EXPECT_EQ(name, exc::job_result_name(static_cast<JobResult>(v))) << v;
}

}  // namespace
