#pragma once
// Typed messages of config/excavator.dbc and their codec with E2E protection.
// FrameCodec binds every message and signal by name from the parsed DBC at start-up (throwing
// DbcError naming anything missing or inconsistent); after that, encode/decode allocate nothing.
// One codec per node: it holds the node's E2E state (alive counter per sent message, last
// counter per received message).
#include <array>
#include <cstddef>
#include <cstdint>

#include "can_frame.hpp"
#include "dbc.hpp"

namespace exc::protocol {

enum class MessageKind : std::uint8_t {
  kOperatorCmd, kSync, kEncBoom, kEncArm, kEncBucket, kValveStatus, kValveCmd, kCtrlStatus, kCtrlRejects,
  kCount
};

// Why a received frame was not accepted. Checked in this order.
enum class Reject : std::uint8_t {
  kNone = 0,
  kUnknownId,        // no message of the frame map has this identifier (or extended/RTR/error frame)
  kWrongFormat,      // FD where the DBC says classic, or the other way round
  kWrongLength,      // data length differs from the DBC's message size
  kBadCrc,           // E2E CRC over data ID and payload does not match
  kRepeatedCounter,  // alive counter equal to or behind the last accepted one (a repetition, an old frame)
  kSkippedCounter,   // alive counter ahead by more than the allowed delta (frames lost)
  kOutOfRange,       // a signal's physical value outside the DBC's [min, max]
  kCount
};
const char* reject_name(Reject r) noexcept;

struct OperatorCmdMsg {
  std::uint8_t request = 0;            // 0 none, 1 arm, 2 disarm
  std::uint8_t controller_select = 0;  // 0 configured, 1 proposed, 2 smoc, 3 esoc, 4 joint_pd
  std::uint8_t contour_select = 0;     // 0 configured, n = n-th configured contour
};
struct SyncMsg {
  std::uint32_t cycle = 0;
};
// Answers carry the low 7 bits of the SYNC's cycle they answer (CANopen's SYNC counter idea):
// the receiver tells an answer to this SYNC from a delayed or replayed one.
inline constexpr std::uint32_t kSyncCycleMask = 0x7F;

struct EncoderMsg {
  std::uint8_t status = 0;             // bit 0: sensor fault
  std::uint32_t position_counts = 0;   // raw 17-bit absolute position (encode uses this)
  std::uint32_t sync_cycle = 0;        // the SYNC's cycle (encode sends its low 7 bits; decode gives them)
  double position_rad = 0;             // decode fills it: counts * factor + offset of the DBC
};
struct ValveStatusMsg {
  std::uint8_t faults = 0;                       // bit 0 watchdog tripped, 1 spool, 2 pressure sensor
  std::array<double, 3> spool_feedback{};        // normalised -1..1 (encode rounds to the DBC's step)
  std::array<std::uint16_t, 3> p_cap_counts{};   // raw transducer counts (encode uses these)
  std::array<std::uint16_t, 3> p_rod_counts{};
  std::array<double, 3> p_cap_pa{}, p_rod_pa{};  // decode fills them from the counts
  std::uint32_t sync_cycle = 0;                  // as EncoderMsg::sync_cycle
};
struct ValveCmdMsg {
  bool enable = false;
  std::array<double, 3> spool{};  // normalised -1..1 (encode rounds to the DBC's step)
};
struct CtrlStatusMsg {
  std::uint8_t mode = 0;             // 0 init, 1 ready, 2 armed, 3 safe
  std::uint8_t controller_kind = 0;  // 0 none, 1 proposed, 2 smoc, 3 esoc, 4 joint_pd
  std::uint8_t contour = 0;
  std::uint16_t faults = 0;
  std::uint32_t cycle = 0;
  double exec_time_s = 0, wake_latency_s = 0, max_exec_time_s = 0;  // encode saturates to the DBC max
  std::uint16_t overruns = 0, rejected_total = 0;
  std::uint8_t first_fault = 0;      // 0 none, else the supervisor's fault number + 1
  std::uint32_t fault_cycle = 0;     // cycle in which it was detected
};
struct CtrlRejectsMsg {
  // Indexed by Reject - 1 (kUnknownId .. kOutOfRange... in enum order, 7 reasons).
  std::array<std::uint16_t, 7> counts{};
};

// A decoded frame: which message, and its content in the matching member.
struct Decoded {
  MessageKind kind = MessageKind::kCount;
  OperatorCmdMsg op;
  SyncMsg sync;
  EncoderMsg enc;      // kEncBoom / kEncArm / kEncBucket
  ValveStatusMsg valve_status;
  ValveCmdMsg valve_cmd;
  CtrlStatusMsg ctrl_status;
  CtrlRejectsMsg ctrl_rejects;
  int joint() const noexcept;  // 0..2 for an encoder message, -1 otherwise
};

struct E2eConfig {
  // Largest accepted step of the alive counter (AUTOSAR MaxDeltaCounter); 1 = no loss tolerated.
  // 3: up to two frames lost in a row cost those frames only (with a smaller step the next, good
  // frame is rejected too, so the gap grows by one period and reaches the supervisor's 3-period
  // input timeout at two losses in a row: once per ~10 s per channel at 1 % loss). Three or more
  // lost in a row are the timeout's to judge.
  std::uint8_t max_delta_counter = 3;
};

namespace detail {
// One signal as the codec uses it: plain data copied from the DBC at construction.
struct SignalLayout {
  std::uint16_t start = 0;
  std::uint8_t length = 0;
  bool is_signed = false;
  double factor = 1, offset = 0, min = 0, max = 0;
  // Raw values whose physical value is inside [min, max] give or take less than half a raw step
  // (and that the bit field can hold), and the same interval unrounded, for encode.
  std::int64_t raw_lo = 0, raw_hi = 0;
  double x_lo = 0, x_hi = 0;
};
// Own signals of the largest message (CTRL_STATUS: 12, VALVE_STATUS: 11) plus CRC and AliveCounter.
inline constexpr std::size_t kMaxSignals = 14;
struct MessageLayout {
  std::uint32_t id = 0;
  std::uint8_t flags = 0;  // kFrameExtended / kFrameFd / kFrameBrs, as the DBC says
  std::uint8_t size = 0;
  std::uint16_t data_id = 0;
  std::uint8_t n_signals = 0;  // entries of sig in use: [0] CRC, [1] AliveCounter, then the own
                               // signals in the codec's fixed order (frame_codec.cpp)
  std::array<SignalLayout, kMaxSignals> sig{};
  std::uint8_t tx_counter = 0;  // alive counter the next sent frame carries
  std::uint8_t rx_last = 0;     // last accepted alive counter
  bool rx_seen = false;         // false until the first frame after construction / reset_e2e
};
}  // namespace detail

class FrameCodec {
 public:
  FrameCodec(const Dbc& dbc, const E2eConfig& e2e = {});

  // Each fills id, flags (FD/BRS per the DBC), len (the DBC's size) and data; advances the
  // message's alive counter (0..14) and writes the CRC. False, and the counter not advanced, if
  // a value is non-finite or outside the DBC's [min, max] (nothing to send; `out` is left as
  // it was). Physical values round to the nearest raw step; within half a step outside
  // [min, max] they are taken as min or max. CtrlStatusMsg's times and counts and
  // CtrlRejectsMsg's counts saturate to [min, max] instead (only NaN and infinity refused).
  // timestamp_ns is set to 0.
  bool encode(const OperatorCmdMsg& m, Frame& out) noexcept;
  bool encode(const SyncMsg& m, Frame& out) noexcept;
  bool encode(int joint, const EncoderMsg& m, Frame& out) noexcept;
  bool encode(const ValveStatusMsg& m, Frame& out) noexcept;
  bool encode(const ValveCmdMsg& m, Frame& out) noexcept;
  bool encode(const CtrlStatusMsg& m, Frame& out) noexcept;
  bool encode(const CtrlRejectsMsg& m, Frame& out) noexcept;

  // Checks and decodes one received frame. On kNone `out` holds the message; on anything else
  // `out.kind` says which message it claimed to be (kCount for an unknown id) and nothing else
  // may be used. Counter steps (mod 15) from the last accepted: 0 repeated; 1..max_delta_counter
  // accepted; up to max(max_delta_counter, 7) skipped (the receiver re-synchronises on it: frames
  // were lost); beyond, behind the last accepted: an old frame, rejected as repeated without
  // touching the state (a delayed or replayed frame cannot make the receiver refuse the next
  // good one). An alive counter of 15
  // (outside 0..14) has no step to check: it is kOutOfRange at the counter check and leaves the
  // state as it was. kOutOfRange for other signals comes after the counter check, so the
  // counter state has advanced.
  Reject decode(const Frame& f, Decoded& out) noexcept;

  // Forget the E2E state (next frame of each message is accepted as the first).
  void reset_e2e() noexcept;

  const Dbc& dbc() const noexcept;

 private:
  using Layout = detail::MessageLayout;
  Layout& layout(MessageKind k) noexcept { return msg_[static_cast<std::size_t>(k)]; }
  // Writes the E2E header into a packed payload, advances the counter and fills the frame.
  void finish(Layout& m, std::array<std::uint8_t, 64>& data, Frame& out) noexcept;

  const Dbc* dbc_;  // the codec keeps a pointer: the Dbc must outlive it
  E2eConfig e2e_;
  std::array<Layout, static_cast<std::size_t>(MessageKind::kCount)> msg_{};
};

// CRC8 SAE J1850: poly 0x1D, init 0xFF, xor-out 0xFF ("123456789" -> 0x4B).
std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t len) noexcept;
// E2E profile 01 style CRC of a frame: J1850 over data_id low byte, data_id high byte, then
// payload bytes 1..len-1 (byte 0 holds the CRC).
std::uint8_t e2e_crc(std::uint16_t data_id, const std::uint8_t* payload, std::size_t len) noexcept;

// Bit access for Intel (little-endian, DBC @1) signals: bit i of the signal is bit (start + i) of
// the payload, counting bit 0 as the least significant bit of byte 0. length 1..64; the caller
// keeps start + length within the payload. No allocation, no exceptions.
std::uint64_t get_raw_unsigned(const std::uint8_t* data, unsigned start, unsigned length) noexcept;
std::int64_t get_raw_signed(const std::uint8_t* data, unsigned start, unsigned length) noexcept;  // two's complement
// Writes the low `length` bits of raw (a signed raw value as its two's complement) and leaves
// every other bit of the payload as it was.
void put_raw(std::uint8_t* data, unsigned start, unsigned length, std::uint64_t raw) noexcept;
// The same on a whole 64-byte payload: one 8-byte load (and store) where the field fits in the
// 8 bytes from its first byte, else the byte-wise forms above (the codec's hot path).
std::uint64_t get_raw_unsigned(const std::array<std::uint8_t, 64>& data, unsigned start, unsigned length) noexcept;
void put_raw(std::array<std::uint8_t, 64>& data, unsigned start, unsigned length, std::uint64_t raw) noexcept;

}  // namespace exc::protocol
