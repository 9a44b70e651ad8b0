#pragma once
// The machine's CANopen encoders (the canopen_cia406 profile, docs/devices.md) as the controller
// node drives them: CiA 301's SYNC producer, and a Cia406Master for each joint that has one. Per
// period on the node's grid (t_us: the period's SYNC time):
//   sync(t)          the first call starts every encoder (NMT reset, then the bring-up); every
//                    call opens the encoders' SYNC window and gives CiA 301's SYNC (no data:
//                    0x1019 = 0, the default every encoder expects)
//   on_frame(f, t)   true when the frame is one of these encoders' (then nothing else may decode it)
//   end_period(t)    the timeouts; position(j) is then this period's angle when the encoder is
//                    operational and one TPDO1 answered this SYNC
//   next_frame(out)  the NMT and SDO frames waiting, at most one an encoder
//   restart_failed(t) every failed encoder brought up again from its NMT reset (the operator's
//                    way back after a device fault: the node calls it on an arm request)
// A joint without a CANopen encoder is never touched. No I/O, no clock, no heap; each call
// costs at most the three encoders' O(1).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware/devices/cia406_master.hpp"
#include "protocol/canopen.hpp"

namespace exc::devices {

class CanopenEncoders {
 public:
  static constexpr std::size_t kJoints = 3;
  // Per joint: whether it has a CANopen encoder, and what the profile's DBC says of it.
  struct Joint {
    bool used = false;
    protocol::canopen::Cia406Encoder encoder;
    protocol::canopen::Cia406Srdo srdo{};  // the safety option's SRDO (refresh_ms 0: none)
    std::uint32_t srdo_tolerance_counts = 0;  // |SRDO - TPDO1| allowed
  };
  using Joints = std::array<Joint, kJoints>;

  CanopenEncoders() noexcept : CanopenEncoders(Joints{}) {}
  explicit CanopenEncoders(const Joints& joints) noexcept;

  bool any() const noexcept { return any_; }
  bool used(std::size_t j) const noexcept { return joints_[j].used; }
  protocol::Frame sync(std::int64_t t_us) noexcept;
  bool on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void end_period(std::int64_t t_us) noexcept;
  bool next_frame(protocol::Frame& out) noexcept;
  bool position(std::size_t j, double& q_rad) const noexcept;
  // Whether joint j's encoder has failed (latched until restart_failed or the next start), and in words.
  bool failed(std::size_t j) const noexcept;
  bool any_failed() const noexcept { return failed(0) || failed(1) || failed(2); }
  std::size_t restart_failed(std::int64_t t_us) noexcept;  // the encoders restarted
  void describe(std::size_t j, std::span<char> out) const noexcept;
  const Cia406Master& master(std::size_t j) const noexcept { return masters_[j]; }

 private:
  static Cia406Master::Config config(const Joint& j) noexcept;

  Joints joints_;
  std::array<Cia406Master, kJoints> masters_;
  bool any_ = false, started_ = false;
  std::size_t next_ = 0;  // the encoder next_frame asks first: no encoder waits behind another
};

}  // namespace exc::devices
