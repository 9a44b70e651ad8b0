#pragma once
// Assembles a job's definition from its frames (JOB_HEADER, then JOB_POINTS Index 1..k, docs/bus.md)
// into a fixed buffer. The frames have passed their E2E check already (the codec); here the
// transfer's own checks: every points frame of this job and in order, all of them within the
// timeout, and the DefinitionCrc over the whole. A new header starts a new transfer (an unfinished
// one is dropped and answered as incomplete). Frames are pushed in by the caller; a finished
// transfer waits in result() until taken. No heap, no I/O; each call is O(1) but the last
// points frame's (the CRC: O(points)).
#include <cstdint>

#include "firmware/job/job_definition.hpp"
#include "protocol/frame_codec.hpp"

namespace exc {

struct JobTransferResult {
  std::uint8_t job_id = 0;
  JobResult result = JobResult::kAccepted;
  std::uint16_t detail = 0;
  JobDefinition definition;  // complete and CRC-checked when result is kAccepted
};

class JobAssembler {
 public:
  // A transfer unfinished `timeout_periods` after its header is incomplete.
  explicit JobAssembler(std::uint32_t timeout_periods) noexcept : timeout_(timeout_periods) {}

  void on_header(const protocol::JobHeaderMsg& h, std::uint32_t cycle) noexcept {
    if (active_) finish(JobResult::kIncomplete, next_index_);
    active_ = true;
    started_ = cycle;
    next_index_ = 1;
    crc_ = h.definition_crc;
    job_id_ = h.job_id;
    JobDefinition& d = building_;
    d = JobDefinition{};
    d.slot = h.slot;
    d.kind = static_cast<JobKind>(h.kind);
    d.point_count = h.point_count;
    d.steps = h.steps;
    if (h.kind != static_cast<std::uint8_t>(JobKind::kPath) && h.point_count != 0) return finish(JobResult::kBadValue, 0);
    if (h.point_count > kMaxJobPoints) return finish(JobResult::kBadValue, 0);
    if (frames_left() == 0) complete();
  }

  void on_points(const protocol::JobPointsMsg& p) noexcept {
    if (!active_) return;  // nothing to belong to: counted by the caller, never used
    if (p.job_id != job_id_ || p.index != next_index_) return finish(JobResult::kWrongSequence, p.index);
    const std::size_t first = (static_cast<std::size_t>(p.index) - 1) * protocol::kJobPointsPerFrame;
    for (std::size_t k = 0; k < protocol::kJobPointsPerFrame && first + k < building_.point_count; ++k) {
      building_.points[2 * (first + k)] = p.steps[2 * k];
      building_.points[2 * (first + k) + 1] = p.steps[2 * k + 1];
    }
    ++next_index_;
    if (frames_left() == 0) complete();
  }

  // Once a period, after the period's frames.
  void tick(std::uint32_t cycle) noexcept {
    if (active_ && cycle - started_ >= timeout_) finish(JobResult::kIncomplete, next_index_);
  }

  bool in_progress() const noexcept { return active_; }
  bool has_result() const noexcept { return has_result_; }
  const JobTransferResult& result() const noexcept { return result_; }
  void take() noexcept { has_result_ = false; }

 private:
  std::size_t frames_left() const noexcept {
    const std::size_t frames = (building_.point_count + protocol::kJobPointsPerFrame - 1) / protocol::kJobPointsPerFrame;
    return frames + 1 - next_index_;
  }
  void complete() noexcept {
    if (job_definition_crc(building_) != crc_) return finish(JobResult::kBadCrc, 0);
    finish(JobResult::kAccepted, 0);
  }
  void finish(JobResult r, std::size_t detail) noexcept {
    active_ = false;
    has_result_ = true;  // a result not taken is overwritten: the newer transfer is the one answered
    result_.job_id = job_id_;
    result_.result = r;
    result_.detail = static_cast<std::uint16_t>(detail);
    result_.definition = building_;
  }

  std::uint32_t timeout_;
  bool active_ = false, has_result_ = false;
  std::uint32_t started_ = 0;
  std::size_t next_index_ = 1;
  std::uint32_t crc_ = 0;
  std::uint8_t job_id_ = 0;
  JobDefinition building_;
  JobTransferResult result_;
};

}  // namespace exc
