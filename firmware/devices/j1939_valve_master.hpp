#pragma once
// A three-section J1939 proportional valve driver as the ECU drives it (the j1939_valve device
// profile, docs/devices.md). The contract:
//   start(t)      claim our address (J1939-81); a node with a lower NAME that claims it wins,
//                 and we send "cannot claim" and fail
//   claiming      claim_wait_us later (J1939-81's 250 ms), a request for address claims: the
//                 driver must answer from its address, with its NAME, within driver_timeout_us
//   ready         commands(): one auxiliary valve command a section, with J1939-71's counter
//                 and checksum in byte 8; each section's status must come, valid, at least every
//                 status_timeout_us, and never say "error"
//   failed        latched, with the reason; a failure that leaves our address ours (the driver
//                 lost, its status lost or in error) still lets commands() send blocked
//                 (neutral) sections; one that loses our address sends nothing
// A status frame with a bad checksum, or a counter not 1..max_counter_delta ahead, is refused,
// counted, never acted on. Frames are pushed in and pulled out by the caller; time comes with
// each call (integer us). No I/O, no clock, no heap; every call is O(1).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "hal/frame_ring.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/j1939.hpp"

namespace exc::devices {

class J1939ValveMaster {
 public:
  static constexpr std::size_t kSections = 3;
  struct Config {
    std::uint8_t address = 0x80, driver_address = 0x90;
    protocol::j1939::Name name;   // ours (not arbitrary-address capable: one address or none)
    std::uint64_t driver_name = 0;  // the driver's NAME (0: whatever NAME holds driver_address)
    std::array<unsigned, kSections> valves{1, 2, 3};  // ISO 11783-7 valve numbers
    std::int64_t claim_wait_us = 250000;
    std::int64_t driver_timeout_us = 500000;
    std::int64_t status_timeout_us = 15000;  // three status periods of 5 ms
    std::uint8_t max_counter_delta = 3;
  };
  enum class State : std::uint8_t { kIdle, kClaiming, kAwaitDriver, kReady, kFailed };
  enum class Failure : std::uint8_t {
    kNone,
    kAddressLost,        // a lower NAME claimed our address
    kNoDriver,           // no claim from the driver's address
    kWrongDriver,        // the driver's address is claimed by another NAME
    kDriverAddressLost,  // the driver sent "cannot claim", or a lower NAME took its address
    kStatusLost,         // no valid status of a section for status_timeout_us
    kDriverError,        // a status says "error"
  };
  static const char* state_name(State s) noexcept;
  static const char* failure_name(Failure f) noexcept;

  struct Counters {
    std::uint64_t statuses = 0;      // valid status frames taken
    std::uint64_t bad_checksum = 0;  // refused
    std::uint64_t bad_counter = 0;   // refused: repeated, old, or too far ahead
    std::uint64_t refused = 0;       // frames of the profile of a wrong form (length, format)
    std::uint64_t claims_defended = 0;  // our address claimed by a higher NAME: we claimed again
  };

  explicit J1939ValveMaster(const Config& c) noexcept : cfg_(c) {}

  void start(std::int64_t t_us) noexcept;
  void on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void tick(std::int64_t t_us) noexcept;
  bool next_frame(protocol::Frame& out) noexcept { return queue_.pop(out); }  // claims and requests, in order
  // This period's valve commands (spool -1..1 per section; ignored and sent blocked unless
  // ready): the frames written to out, 0 when our address is not ours to send from.
  std::size_t commands(const std::array<double, kSections>& spool, std::span<protocol::Frame, kSections> out) noexcept;

  State state() const noexcept { return state_; }
  Failure failure() const noexcept { return failure_; }
  bool ready() const noexcept { return state_ == State::kReady; }
  // The last valid status of a section, and when it came.
  const protocol::j1939::ValveStatus& status(std::size_t section) const noexcept { return status_[section]; }
  const Counters& counters() const noexcept { return n_; }
  std::uint64_t other_name() const noexcept { return other_name_; }  // the NAME a failure names
  void describe(std::span<char> out) const noexcept;  // the failure in words; for the shell

 private:
  void fail(Failure f, std::int64_t t_us) noexcept;
  void push(const protocol::Frame& f) noexcept { queue_.push(f); }
  void on_claim(std::uint8_t source, std::uint64_t name, std::int64_t t_us) noexcept;
  void on_status(const protocol::Frame& f, std::size_t section, std::int64_t t_us) noexcept;
  bool address_ours() const noexcept {
    return state_ != State::kIdle && !(state_ == State::kFailed && failure_ == Failure::kAddressLost);
  }

  Config cfg_;
  State state_ = State::kIdle;
  Failure failure_ = Failure::kNone;
  std::int64_t claimed_us_ = 0, deadline_us_ = 0, failed_at_us_ = 0;
  std::array<std::int64_t, kSections> status_us_{};
  std::array<protocol::j1939::ValveStatus, kSections> status_{};
  std::array<std::int16_t, kSections> last_counter_{-1, -1, -1};
  std::uint8_t counter_ = 0;
  std::uint64_t other_name_ = 0;
  bool driver_seen_ = false;
  hal::FrameRing queue_{4};  // a claim, a request, a defence: never more than 3 wait
  Counters n_;
};

}  // namespace exc::devices
