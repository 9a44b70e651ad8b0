#include "firmware/devices/canopen_encoders.hpp"

#include <numbers>

#include "firmware/devices/text_out.hpp"

namespace exc::devices {

Cia406Master::Config CanopenEncoders::config(const Joint& j) noexcept {
  Cia406Master::Config c;
  c.node_id = j.encoder.node_id;
  c.counts_per_rev = j.encoder.counts_per_rev;
  c.srdo = j.srdo;
  c.srdo_tolerance_counts = j.srdo_tolerance_counts;
  return c;
}

CanopenEncoders::CanopenEncoders(const Joints& joints) noexcept
    : joints_(joints), masters_{Cia406Master(config(joints[0])), Cia406Master(config(joints[1])), Cia406Master(config(joints[2]))} {
  for (const Joint& j : joints_) any_ = any_ || j.used;
}

protocol::Frame CanopenEncoders::sync(std::int64_t t_us) noexcept {
  for (std::size_t j = 0; j < kJoints; ++j) {
    if (!joints_[j].used) continue;
    if (!started_) masters_[j].start(t_us);
    masters_[j].on_sync(t_us);
  }
  started_ = true;
  static_assert(protocol::canopen::kSyncCounterOverflow == 0, "a counting SYNC would need 0x1019 written");
  return protocol::canopen::sync_frame();
}

bool CanopenEncoders::on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept {
  for (std::size_t j = 0; j < kJoints; ++j) {
    if (!joints_[j].used || !masters_[j].owns(f)) continue;
    masters_[j].on_frame(f, t_us);
    return true;
  }
  return false;
}

void CanopenEncoders::end_period(std::int64_t t_us) noexcept {
  for (std::size_t j = 0; j < kJoints; ++j)
    if (joints_[j].used) masters_[j].tick(t_us);
}

bool CanopenEncoders::next_frame(protocol::Frame& out) noexcept {
  for (std::size_t k = 0; k < kJoints; ++k) {
    const std::size_t j = (next_ + k) % kJoints;
    if (joints_[j].used && masters_[j].next_frame(out)) {
      next_ = (j + 1) % kJoints;
      return true;
    }
  }
  return false;
}

bool CanopenEncoders::position(std::size_t j, double& q_rad) const noexcept {
  std::uint32_t counts = 0;
  if (!joints_[j].used || !masters_[j].position(counts)) return false;
  const protocol::canopen::Cia406Encoder& e = joints_[j].encoder;
  q_rad = static_cast<double>(counts) * (2.0 * std::numbers::pi / static_cast<double>(e.counts_per_rev)) + e.offset_rad;
  return true;
}

bool CanopenEncoders::failed(std::size_t j) const noexcept {
  return joints_[j].used && masters_[j].state() == Cia406Master::State::kFailed;
}

std::size_t CanopenEncoders::restart_failed(std::int64_t t_us) noexcept {
  std::size_t n = 0;
  for (std::size_t j = 0; j < kJoints; ++j) {
    if (!failed(j)) continue;
    masters_[j].start(t_us);
    ++n;
  }
  return n;
}

void CanopenEncoders::describe(std::size_t j, std::span<char> out) const noexcept {
  if (!joints_[j].used) {
    TextOut(out).add("joint %zu: no CANopen encoder", j);
    return;
  }
  masters_[j].describe(out);
}

}  // namespace exc::devices
