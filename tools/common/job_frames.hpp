#pragma once
// A job transfer as its senders (excavator_operator, the bench) put it on the bus: the frames in
// order, and the controller's answer in words. Start-up and tool code (allocates).
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware/job/job_definition.hpp"
#include "protocol/frame_codec.hpp"

namespace exc {

// JOB_HEADER, then JOB_POINTS 1..n, each through `codec` (its counters advance). A sender spaces
// them by the DBC's GenMsgDelayTime (JOB_HEADER's min_gap_ms).
inline std::vector<protocol::Frame> encode_job(protocol::FrameCodec& codec, const JobDefinition& def, std::uint8_t id) {
  std::vector<protocol::Frame> frames(1 + job_point_frames(def));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const bool encoded = i == 0 ? codec.encode(job_header_of(def, id), frames[i])
                                : codec.encode(job_points_of(def, id, static_cast<std::uint8_t>(i)), frames[i]);
    if (!encoded) throw std::runtime_error("cannot encode frame " + std::to_string(i) + " of job " + std::to_string(id));
  }
  return frames;
}

// "accepted (detail 0); stored jobs: 1,3"
inline std::string describe_job_ack(const protocol::JobAckMsg& a) {
  std::string stored;
  for (unsigned k = 0; k < kJobSlots; ++k)
    if (a.stored_jobs & (1u << k)) stored += (stored.empty() ? "" : ",") + std::to_string(k + 1);
  return std::string(job_result_name(static_cast<JobResult>(a.result))) + " (detail " + std::to_string(a.detail) +
         "); stored jobs: " + (stored.empty() ? "none" : stored);
}

}  // namespace exc
