#pragma once
// One CiA 406 absolute encoder as the ECU drives it (the canopen_cia406 device profile,
// docs/devices.md): the ECU is its NMT master and SDO client. The contract:
//   start(t)        NMT reset communication; the encoder's boot-up heartbeat must follow
//                   within boot_timeout_us
//   configuring     the SDO downloads of kStartupSteps, one at a time, each answered within
//                   sdo_timeout_us (an abort or a wrong answer fails at once)
//   starting        NMT start; an operational heartbeat must follow within start_timeout_us
//   operational     a heartbeat at least every heartbeat_timeout_us, always "operational"; the
//                   position is this SYNC's when one TPDO1 of 4 bytes came within
//                   sync_window_us of on_sync() and before the next one, below counts_per_rev
//   with the SRDO   (the safety option, Config::srdo): before the NMT start, SDO uploads of
//                   0x13FE:00 (must be 0xA5, valid) and 0x13FF:01 (must be the signature of the
//                   SRDO the DBC gives); operational, an SrdoConsumer checks SRDO 1 (SCT, SRVT,
//                   the inverse), and each valid pair's position must be within
//                   srdo_tolerance_counts of the TPDO1 last taken when its normal frame came, if
//                   that was in this SYNC's window or the last one's (a second channel of the
//                   position; an older TPDO1 is not compared, and the pair is counted unchecked)
//   failed          latched, with the reason (failure(), describe()); nothing leaves it but a
//                   new start(). The caller puts the machine in its safe state.
// Frames are pushed in and pulled out by the caller; time comes with each call (integer us,
// so that each timeout falls in a known period). No I/O,
// no clock, no heap; every call is O(1).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware/devices/srdo_consumer.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/canopen.hpp"

namespace exc::devices {

class Cia406Master {
 public:
  struct Config {
    std::uint8_t node_id = 0;
    std::uint32_t counts_per_rev = 1u << 17;  // written to 0x6001 and 0x6002 (single turn)
    std::uint16_t heartbeat_ms = 10;          // written to 0x1017, the encoder's producer time
    std::int64_t heartbeat_timeout_us = 25000;  // consumer time: no heartbeat for longer fails
    std::uint32_t sync_window_us = 500;         // written to 0x1007; a later TPDO1 is not this SYNC's
    std::int64_t boot_timeout_us = 1000000;
    std::int64_t sdo_timeout_us = 100000;
    std::int64_t start_timeout_us = 200000;
    // The safety option: SRDO 1 as the DBC gives it (refresh_ms 0: no SRDO).
    protocol::canopen::Cia406Srdo srdo{};
    std::int64_t srdo_sct_us = 25000;   // 2.5 refresh times: one lost pair is tolerated, two are not
    std::int64_t srdo_srvt_us = 5000;
    // |SRDO - TPDO1| allowed (the node sets it from the joint's speed limit: the two samples are
    // at most a period and the SYNC window apart).
    std::uint32_t srdo_tolerance_counts = 0;
  };
  enum class State : std::uint8_t { kIdle, kAwaitBootUp, kConfiguring, kStarting, kOperational, kFailed };
  enum class Failure : std::uint8_t {
    kNone,
    kNoBootUp,             // no boot-up heartbeat after the reset
    kSdoTimeout,           // a start-up transfer not answered
    kSdoAbort,             // a start-up transfer aborted (abort_code())
    kSdoBadAnswer,         // answered for another object, or with another command
    kStayedPreOperational, // NMT start sent, no operational heartbeat
    kHeartbeatLost,        // operational, then no heartbeat for longer than heartbeat_timeout_us
    kLeftOperational,      // a heartbeat with another state (last_nmt_state())
    kRestarted,            // a boot-up after the reset: the encoder restarted
    kBadPdoLength,         // a TPDO1 that is not 4 bytes: its mapping is not the one written
    kEmergency,            // an EMCY with an error code (emergency_code())
    kSrdoNotValid,         // 0x13FE is not 0xA5: the safety configuration was never validated
    kSrdoSignature,        // 0x13FF:01 is not the signature of the SRDO the ECU expects
    kSrdoFailed,           // the SRDO consumer failed (srdo().failure())
    kSrdoMismatch,         // an SRDO position more than srdo_tolerance_counts from TPDO1's
  };
  static const char* state_name(State s) noexcept;
  static const char* failure_name(Failure f) noexcept;

  // The start-up downloads, in order (CiA 406 scaling, then CiA 301's PDO mapping procedure:
  // invalidate, clear, map, count, transmission type, validate; then the SYNC window and the
  // heartbeat). Values the table cannot hold come from the Config.
  enum class Value : std::uint8_t { kConst, kCountsPerRev, kTpdoInvalid, kTpdoValid, kSyncWindow, kHeartbeat };
  struct Step {
    std::uint16_t index;
    std::uint8_t sub, bytes;
    Value value;
    std::uint32_t constant;
  };
  static constexpr std::array<Step, 11> kStartupSteps{{
      {0x6000, 0, 2, Value::kConst, 0x0004},  // operating parameters: scaling on, clockwise
      {0x6001, 0, 4, Value::kCountsPerRev, 0},
      {0x6002, 0, 4, Value::kCountsPerRev, 0},  // total measuring range: one turn
      {0x1800, 1, 4, Value::kTpdoInvalid, 0},
      {0x1A00, 0, 1, Value::kConst, 0},
      {0x1A00, 1, 4, Value::kConst, 0x60040020},  // position value 0x6004, 32 bits
      {0x1A00, 0, 1, Value::kConst, 1},
      {0x1800, 2, 1, Value::kConst, 1},  // synchronous, every SYNC
      {0x1800, 1, 4, Value::kTpdoValid, 0},
      {0x1007, 0, 4, Value::kSyncWindow, 0},
      {0x1017, 0, 2, Value::kHeartbeat, 0},
  }};
  protocol::canopen::SdoEntry entry(const Step& s) const noexcept;
  // With the SRDO, the uploads after the downloads: what each must read.
  enum class Check : std::uint8_t { kSrdoValid, kSrdoSignature };
  struct Upload {
    std::uint16_t index;
    std::uint8_t sub;
    Check check;
  };
  static constexpr std::array<Upload, 2> kSrdoUploads{{
      {0x13FE, 0, Check::kSrdoValid},
      {0x13FF, 1, Check::kSrdoSignature},
  }};
  std::uint32_t expected(const Upload& u) const noexcept;

  struct Counters {
    std::uint64_t positions = 0;      // TPDO1s taken as their SYNC's
    std::uint64_t late = 0;           // TPDO1s outside the window (not used)
    std::uint64_t doubled = 0;        // windows with a second TPDO1 (neither used)
    std::uint64_t refused = 0;        // frames of this node of a wrong form (length, format, a count
                                      // beyond the range), not acted on
    std::uint64_t unexpected = 0;     // well-formed frames the state does not expect (ignored)
    std::uint64_t heartbeats = 0;
    std::uint64_t srdo_unchecked = 0; // valid SRDO pairs with no TPDO1 of this or the last window to compare
  };

  explicit Cia406Master(const Config& c) noexcept;

  void start(std::int64_t t_us) noexcept;
  // Whether a frame is this encoder's (the caller routes by identifier).
  bool owns(const protocol::Frame& f) const noexcept;
  void on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void on_sync(std::int64_t t_us) noexcept;  // the ECU sent SYNC: a new window opens
  void tick(std::int64_t t_us) noexcept;     // the timeouts
  // The frame to send next (NMT, SDO), at most one waiting; false when none.
  bool next_frame(protocol::Frame& out) noexcept;

  State state() const noexcept { return state_; }
  Failure failure() const noexcept { return failure_; }
  // This window's position in counts, when the state is operational and one TPDO1 came in time.
  bool position(std::uint32_t& counts) const noexcept;
  const Counters& counters() const noexcept { return n_; }
  std::uint32_t abort_code() const noexcept { return abort_code_; }
  std::uint8_t last_nmt_state() const noexcept { return last_state_; }
  std::uint16_t emergency_code() const noexcept { return emcy_code_; }
  // The start-up step a configuring failure happened at: a download's index in kStartupSteps,
  // then kSrdoUploads' after them; kNoStep when the failure was not in a step.
  static constexpr std::size_t kNoStep = 0xFF;
  std::size_t failed_step() const noexcept { return failed_step_; }
  bool has_srdo() const noexcept { return cfg_.srdo.refresh_ms != 0; }
  std::uint32_t srdo_tolerance_counts() const noexcept { return cfg_.srdo_tolerance_counts; }
  const SrdoConsumer& srdo() const noexcept { return srdo_; }
  // The failure in words ("node 0x21: SDO abort 0x06090030 (invalid value for parameter) writing
  // 0x6001:00 = 131072"); snprintf into `out`, truncated to fit. For the shell, not the cycle.
  void describe(std::span<char> out) const noexcept;

 private:
  void fail(Failure f, std::int64_t t_us) noexcept;
  void send(const protocol::Frame& f) noexcept;
  void send_step(std::int64_t t_us) noexcept;
  void on_heartbeat(std::uint8_t s, std::int64_t t_us) noexcept;
  void on_sdo_answer(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void on_tpdo(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void on_srdo(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void on_upload_answer(const protocol::canopen::SdoFields& a, std::int64_t t_us) noexcept;
  std::size_t steps() const noexcept { return kStartupSteps.size() + (has_srdo() ? kSrdoUploads.size() : 0); }
  void operational(std::int64_t t_us) noexcept;

  Config cfg_;
  State state_ = State::kIdle;
  Failure failure_ = Failure::kNone;
  std::size_t step_ = 0, failed_step_ = kNoStep;
  std::int64_t deadline_us_ = 0, last_heartbeat_us_ = 0, failed_at_us_ = 0, sync_us_ = 0;
  bool window_ = false, have_position_ = false, doubled_ = false, have_last_ = false;
  std::uint32_t counts_ = 0, abort_code_ = 0;
  std::uint32_t last_counts_ = 0;      // the last TPDO1 taken
  std::uint32_t counts_at_normal_ = 0; // ... when the open SRDO pair's normal frame came
  bool have_at_normal_ = false;
  std::uint32_t syncs_since_tpdo_ = 0; // SYNCs since the last TPDO1 taken
  std::uint32_t read_value_ = 0;       // the failed upload's value, or the disagreeing SRDO position
  std::uint16_t signature_ = 0;        // the SRDO's expected signature
  SrdoConsumer srdo_;
  std::uint64_t srdo_pairs_seen_ = 0;
  std::uint8_t last_state_ = 0;
  std::uint16_t emcy_code_ = 0;
  protocol::Frame out_{};
  bool out_pending_ = false;
  Counters n_;
};

}  // namespace exc::devices
