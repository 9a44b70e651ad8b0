// Jobs through the controller node (frames in, frames out): a job sent over the bus is checked,
// stored and answered in JOB_ACK, chosen with ContourSelect at the arm and followed; each
// refusal names its reason and changes nothing stored; the running job is not replaced while
// armed; nothing is allocated while a definition is received and checked, nor from the arm of a
// next pass through its approach move.
#include <gtest/gtest.h>

#include <optional>
#include <span>
#include <vector>

#include "firmware/job/job_definition.hpp"
#include "tests/support/allocation_counter.hpp"
#include "tests/support/dbc_value_table.hpp"
#include "tests/support/node_harness.hpp"

namespace {

using exc::JobDefinition;
using exc::JobField;
using exc::JobKind;
using exc::JobResult;
using exc::protocol::Frame;
using exc::protocol::MessageKind;

constexpr auto kArm = static_cast<std::uint8_t>(exc::protocol::OperatorRequest::kArm);
constexpr auto kDisarm = static_cast<std::uint8_t>(exc::protocol::OperatorRequest::kDisarm);

// Case 1's line with another travel (so that it differs from the configured contour).
JobDefinition line(std::uint8_t slot, double travel_m = -0.5) {
  JobDefinition d;
  d.slot = slot;
  d.kind = JobKind::kLine;
  d[JobField::kBucketAngle] = -100000;  // -100 deg
  d[JobField::kLineStartX] = 230000;    // 2.3 m
  d[JobField::kLineStartY] = -40000;    // -0.4 m
  d[JobField::kLineTravel] = static_cast<std::int32_t>(travel_m * 1e5);
  d[JobField::kLineMoveTime] = 8000;  // 8 s
  return d;
}

// A path from Case 1's start along a rounded corner (the trench's dimensions).
JobDefinition corner(std::uint8_t slot) {
  JobDefinition d;
  d.slot = slot;
  d.kind = JobKind::kPath;
  d.point_count = 3;
  d.points = {230000, -40000, 210000, -60000, 180000, -60000};
  d[JobField::kBucketAngle] = -100000;
  d[JobField::kPathCornerRadius] = 15000;  // 0.15 m
  d[JobField::kPathTransition] = 6000;     // 0.06 m
  d[JobField::kPathSpeed] = 12000;         // 0.12 m/s
  d[JobField::kPathRamp] = 500;            // 0.5 s
  return d;
}

struct JobHarness : exc::test::NodeHarness {
  using NodeHarness::NodeHarness;
  exc::protocol::FrameCodec jobs{dbc};  // the operator's job sender
  std::vector<exc::protocol::JobAckMsg> acks;
  std::uint8_t last_contour = 0;
  std::uint8_t last_pass = 0;  // CTRL_STATUS PassState

  // One period at rest at the configured start pose, with these frames after the answers.
  void period_with(std::span<const Frame> extra = {}) {
    node.begin_cycle();
    for (int j = 0; j < 3; ++j) node.on_frame(encoder(j, sc.controller.q_initial[j]));
    node.on_frame(valve_status());
    for (const Frame& f : extra) node.on_frame(f);
    const auto& out = node.end_cycle();
    exc::protocol::Decoded d;
    for (std::size_t i = 0; i < out.count; ++i) {
      if (reader.decode(out.frames[i], d) != exc::protocol::Reject::kNone) continue;
      if (d.kind == MessageKind::kJobAck) acks.push_back(d.job_ack);
      if (d.kind == MessageKind::kCtrlStatus) last_contour = d.ctrl_status.contour, last_pass = d.ctrl_status.pass_state;
    }
  }
  void period_one(const Frame& f) { period_with(std::span<const Frame>(&f, 1)); }
  std::vector<Frame> frames_of(const JobDefinition& d, std::uint8_t id) {
    std::vector<Frame> v;
    Frame f;
    EXPECT_TRUE(jobs.encode(exc::job_header_of(d, id), f));
    v.push_back(f);
    for (std::size_t i = 1; i <= exc::job_point_frames(d); ++i) {
      EXPECT_TRUE(jobs.encode(exc::job_points_of(d, id, static_cast<std::uint8_t>(i)), f));
      v.push_back(f);
    }
    return v;
  }
  // Sends the frames one a period, then runs periods until the answer (at most `periods`).
  std::optional<exc::protocol::JobAckMsg> send(const std::vector<Frame>& frames, int periods = 300) {
    const std::size_t before = acks.size();
    for (const Frame& f : frames) period_one(f);
    for (int i = 0; i < periods && acks.size() == before; ++i) period_with();
    if (acks.size() == before) return std::nullopt;
    EXPECT_EQ(acks.size(), before + 1) << "one answer per transfer";
    return acks[before];
  }
  // Armed for the last 100 periods or so: the reference is `c` at some time near 0.1 s after
  // the arm, bit for bit (runs the periods the first time it is asked).
  bool follows_after_100_periods(const exc::Contour& c) {
    if (!ran_100_) {
      for (int i = 0; i < 100; ++i) period_with();
      ran_100_ = true;
    }
    EXPECT_EQ(node.mode(), exc::NodeMode::kArmed);
    const exc::Vec3 r = node.last_output().control.r_ref;
    for (int k = 90; k <= 110; ++k)
      if (c.at(k * 1e-3).r == r) return true;
    return false;
  }
  bool ran_100_ = false;
  void arm(std::uint8_t contour, std::uint8_t controller = 0) {
    ran_100_ = false;
    period_one(request(kArm, controller, contour));
  }
};

void expect_answer(const std::optional<exc::protocol::JobAckMsg>& a, JobResult r, std::uint8_t slot, std::uint8_t id) {
  ASSERT_TRUE(a.has_value()) << "no JOB_ACK";
  EXPECT_EQ(a->result, static_cast<std::uint8_t>(r)) << exc::job_result_name(static_cast<JobResult>(a->result));
  EXPECT_EQ(a->slot, slot);
  EXPECT_EQ(a->job_id, id);
}

TEST(NodeJobs, AJobIsCheckedStoredAnsweredAndFollowedFromTheNextArm) {
  JobHarness h;
  h.period_with();
  EXPECT_EQ(h.node.stored_jobs(), 1u);  // the scenario's contour is slot 1
  const auto a = h.send(h.frames_of(line(2), 11));
  expect_answer(a, JobResult::kAccepted, 2, 11);
  EXPECT_EQ(a->stored_jobs, 0b11u);
  h.arm(2);
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(h.node.active_job(), 2u);
  h.period_with();
  EXPECT_EQ(h.last_contour, 2u);
  // The job's travel (-0.5 m) is what the controller follows: after 100 periods its reference is
  // the job's contour at some time near 0.1 s after the arm, bit for bit, never the scenario's.
  exc::Contour job;
  ASSERT_TRUE(exc::build_job_contour(line(2), h.machine.limits.max_path_curvature, job).ok());
  EXPECT_TRUE(h.follows_after_100_periods(job));
  EXPECT_FALSE(h.follows_after_100_periods(h.sc.controller.contour));
  h.period_one(h.request(kDisarm));
  h.period_with();
  h.arm(1);
  EXPECT_EQ(h.node.active_job(), 1u);
  h.period_with();
  EXPECT_EQ(h.last_contour, 1u);
}

// As on a machine: started with the tuning only, the node holds no job and refuses every arm
// until one is stored and selected; then it follows it as it follows the same contour from a file.
TEST(NodeJobs, ANodeStartedWithTheTuningOnlyArmsOnlyOnAStoredJob) {
  JobHarness h("case1_horizontal", false, true);
  h.period_with();
  EXPECT_EQ(h.node.stored_jobs(), 0u);
  EXPECT_EQ(h.node.active_job(), 0u);
  EXPECT_EQ(h.last_contour, 0u);
  for (const std::uint8_t slot : {std::uint8_t{0}, std::uint8_t{1}, std::uint8_t{3}}) {
    h.period_with();
    h.arm(slot);
    EXPECT_EQ(h.node.mode(), exc::NodeMode::kReady) << "slot " << int{slot};
    EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kUnknownContour) << "slot " << int{slot};
  }
  ASSERT_TRUE(h.sc.job.has_value());
  expect_answer(h.send(h.frames_of(*h.sc.job, 4)), JobResult::kAccepted, 1, 4);
  EXPECT_EQ(h.node.stored_jobs(), 1u);
  h.period_with();
  h.arm(1);
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(h.node.active_job(), 1u);
  EXPECT_TRUE(h.follows_after_100_periods(h.sc.controller.contour));
}

// An arm while armed: refused while the pass runs; once it has ended at rest (PassState ended on
// the bus), it starts the next pass with the approach move, the machine armed throughout.
TEST(NodeJobs, AnArmWhileAPassRunsIsRefusedAndAtItsEndStartsTheNext) {
  using exc::PassState;
  JobHarness h;
  h.period_with();
  EXPECT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kNone));
  h.arm(1);
  ASSERT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  h.period_with();
  EXPECT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kContour));
  h.arm(1);
  EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kNotReady);
  EXPECT_EQ(h.node.counters().passes, 0u);
  // The harness's machine stands still: the pass ends with the contour's motion (8 s).
  const double end_s = h.sc.controller.contour.motion_end();
  for (int k = 0; k < static_cast<int>(end_s * 1e3) + 10 && h.last_pass != static_cast<std::uint8_t>(PassState::kEnded); ++k)
    h.period_one(h.heartbeat());  // the operator stays present
  ASSERT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kEnded)) << "mode " << int{static_cast<std::uint8_t>(h.node.mode())} << ", first fault " << int{h.node.supervisor().first_fault()};
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  expect_answer(h.send(h.frames_of(line(2), 5)), JobResult::kAccepted, 2, 5);
  {  // in a period without every answer: refused (the move is planned from a measured pose, as at an arm)
    const Frame arm2 = h.request(kArm, 0, 2);
    h.node.begin_cycle();
    for (int j = 0; j < 2; ++j) h.node.on_frame(h.encoder(j, h.sc.controller.q_initial[j]));
    h.node.on_frame(h.valve_status());
    h.node.on_frame(arm2);
    h.node.end_cycle();
    EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kInputsIncomplete);
    EXPECT_EQ(h.node.counters().passes, 0u);
    EXPECT_FALSE(h.node.approaching());
  }
  h.arm(2);
  EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kNone);
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  EXPECT_TRUE(h.node.approaching());
  EXPECT_EQ(h.node.active_job(), 2u);
  EXPECT_EQ(h.node.counters().passes, 1u);
  h.period_with();
  EXPECT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kApproach));
}

TEST(NodeJobs, ThePassStatesValueTableIsTheFirmwaresNames) {
  const auto values = exc::test::dbc_value_table("CTRL_STATUS", "PassState");
  ASSERT_EQ(values.size(), 4u);
  for (const auto& [v, name] : values) EXPECT_EQ(name, exc::pass_state_name(static_cast<exc::PassState>(v))) << v;
}

TEST(NodeJobs, APathJobIsCheckedOverManyPeriods) {
  JobHarness h;
  h.period_with();
  const std::size_t sent = h.acks.size();
  const auto frames = h.frames_of(corner(5), 3);
  ASSERT_EQ(frames.size(), 2u);
  for (const Frame& f : frames) h.period_one(f);
  // 2001 samples at 20 a period: no answer for the first 100 periods after the last frame.
  for (int i = 0; i < 99; ++i) h.period_with();
  EXPECT_EQ(h.acks.size(), sent);
  const auto a = h.send({}, 5);
  expect_answer(a, JobResult::kAccepted, 5, 3);
  EXPECT_EQ(h.node.stored_jobs(), 0b10001u);
}

TEST(NodeJobs, EachBadJobIsRefusedWithItsReasonAndChangesNothing) {
  JobHarness h;
  h.period_with();
  ASSERT_EQ(h.send(h.frames_of(line(4), 1))->result, 0);  // slot 4 holds a good job
  const std::uint16_t stored = h.node.stored_jobs();
  struct Bad {
    JobDefinition def;
    JobResult why;
  };
  JobDefinition far = line(4);
  far[JobField::kLineStartX] = 900000;  // 9 m: outside the tip box
  JobDefinition reach = line(4);
  reach[JobField::kLineTravel] = 200000;  // +2 m from 2.3 m: the arm's range ends first (near 2.49 m)
  JobDefinition tight = corner(4);
  tight[JobField::kPathCornerRadius] = 5000;  // 0.05 m, below 1 / max_path_curvature
  tight[JobField::kPathTransition] = 0;       // (0.06 m clothoids would not fit the smaller arc)
  JobDefinition fast = corner(4);
  fast[JobField::kPathSpeed] = 150000;  // 1.5 m/s
  fast[JobField::kPathRamp] = 50;
  JobDefinition zero_time = line(4);
  zero_time[JobField::kLineMoveTime] = 0;
  for (const Bad& b : {Bad{far, JobResult::kOutsideTipBox}, Bad{reach, JobResult::kJointRange},
                       Bad{tight, JobResult::kCornerTooTight}, Bad{fast, JobResult::kJointSpeed},
                       Bad{zero_time, JobResult::kBadValue}}) {
    expect_answer(h.send(h.frames_of(b.def, 9)), b.why, 4, 9);
    EXPECT_EQ(h.node.stored_jobs(), stored);
  }
  // A corrupted definition: the header's CRC over other numbers.
  auto frames = h.frames_of(corner(4), 7);
  {
    auto header = exc::job_header_of(corner(4), 7);
    header.definition_crc ^= 0x10u;
    Frame f;
    ASSERT_TRUE(h.jobs.encode(header, f));
    frames[0] = f;
  }
  expect_answer(h.send(frames), JobResult::kBadCrc, 4, 7);
  // The points frame lost: the transfer times out (0.2 s).
  frames = h.frames_of(corner(4), 8);
  frames.pop_back();
  const auto timed_out = h.send(frames, 400);
  expect_answer(timed_out, JobResult::kIncomplete, 4, 8);
  // A points frame of another job in between: wrong sequence.
  frames = h.frames_of(corner(4), 6);
  frames.insert(frames.begin() + 1, h.frames_of(corner(4), 5)[1]);
  expect_answer(h.send(frames), JobResult::kWrongSequence, 4, 6);
  EXPECT_EQ(h.node.stored_jobs(), stored);
  EXPECT_EQ(h.node.counters().jobs_refused, 8u);
  // An empty slot cannot be armed.
  h.arm(9);
  EXPECT_NE(h.node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(h.node.last_refusal(), exc::ArmRefusal::kUnknownContour);
}

TEST(NodeJobs, TheRunningJobIsNotReplacedWhileArmed) {
  JobHarness h;
  h.period_with();
  h.arm(1);
  ASSERT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  expect_answer(h.send(h.frames_of(line(1), 2)), JobResult::kActiveJob, 1, 2);
  // Another slot is fine while armed.
  expect_answer(h.send(h.frames_of(line(3), 4)), JobResult::kAccepted, 3, 4);
  EXPECT_EQ(h.node.stored_jobs(), 0b101u);
  // Disarmed, slot 1 may be replaced; the next arm (ContourSelect 0: the active slot) follows it.
  h.period_one(h.request(kDisarm));
  expect_answer(h.send(h.frames_of(line(1), 5)), JobResult::kAccepted, 1, 5);
  h.period_with();
  h.arm(0);
  exc::Contour replaced;
  ASSERT_TRUE(exc::build_job_contour(line(1), h.machine.limits.max_path_curvature, replaced).ok());
  EXPECT_TRUE(h.follows_after_100_periods(replaced));
  EXPECT_FALSE(h.follows_after_100_periods(h.sc.controller.contour));
}

TEST(NodeJobs, ASecondTransferWhileOneIsCheckedIsBusy) {
  JobHarness h;
  h.period_with();
  const auto first = h.frames_of(corner(2), 1), second = h.frames_of(line(3), 2);
  for (const Frame& f : first) h.period_one(f);
  const auto busy = h.send(second, 1);
  expect_answer(busy, JobResult::kBusy, 3, 2);
  expect_answer(h.send({}), JobResult::kAccepted, 2, 1);
}

TEST(NodeJobs, NothingIsAllocatedWhileAJobIsReceivedAndChecked) {
  ASSERT_TRUE(exc::test::counter_sees_an_allocation());
  JobHarness h;
  h.period_with();
  const auto frames = h.frames_of(corner(6), 1);
  h.acks.reserve(16);
  // Periods as the loop runs them, every input prepared before counting.
  const long n = exc::test::allocations_in([&] {
    for (const Frame& f : frames) h.period_one(f);
    for (int i = 0; i < 110; ++i) h.period_with();
  });
  EXPECT_EQ(n, 0);
  ASSERT_EQ(h.acks.size(), 1u);
  EXPECT_EQ(h.acks[0].result, 0);
}

// The next pass, from the arm that starts it through the approach move to the contour's takeover
// (the move planned and checked, the controllers built again in place), allocates nothing.
TEST(NodeJobs, NothingIsAllocatedFromTheNextPassArmThroughItsApproach) {
  using exc::PassState;
  ASSERT_TRUE(exc::test::counter_sees_an_allocation());
  JobHarness h;
  h.acks.reserve(16);
  h.period_with();
  h.arm(1);
  ASSERT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  const double end_s = h.sc.controller.contour.motion_end();
  for (int k = 0; k < static_cast<int>(end_s * 1e3) + 10 && h.last_pass != static_cast<std::uint8_t>(PassState::kEnded); ++k)
    h.period_one(h.heartbeat());
  ASSERT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kEnded));
  expect_answer(h.send(h.frames_of(line(2), 5)), JobResult::kAccepted, 2, 5);
  const long n = exc::test::allocations_in([&] {
    h.arm(2);
    for (int k = 0; k < 1500 && h.node.approaching(); ++k) h.period_one(h.heartbeat());
    for (int k = 0; k < 10; ++k) h.period_with();
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(h.node.counters().passes, 1u);
  EXPECT_EQ(h.node.counters().approaches, 1u);
  EXPECT_FALSE(h.node.approaching()) << "the contour took over";
  EXPECT_EQ(h.node.mode(), exc::NodeMode::kArmed);
  EXPECT_EQ(h.last_pass, static_cast<std::uint8_t>(PassState::kContour));
}

}  // namespace
