#pragma once
// Worst-case bus load of the frame map: each message's worst-case (maximum bit stuffing) frame
// length and time, summed per second over the periodic messages. Two figures: the map as it is
// (CAN FD where the DBC says FD) and the same content on classic CAN only.
#include <cstdint>
#include <string>
#include <vector>

#include "protocol/dbc.hpp"

namespace exc::protocol {

// Worst-case bits of one classic CAN data frame with n data bytes, including the 3-bit
// interframe space (Davis et al. 2007, eq. 1).
std::uint32_t classic_frame_bits(unsigned n, bool extended) noexcept;

// Worst-case bits of one CAN FD frame with n data bytes, split by the bit rate they go at when
// the bit-rate switch is on: the arbitration and end part at the nominal rate, the data phase at
// the data rate.
struct FdFrameBits {
  std::uint32_t nominal = 0;
  std::uint32_t data = 0;
  std::uint32_t total() const noexcept { return nominal + data; }
};
FdFrameBits fd_frame_bits(unsigned n, bool extended) noexcept;

// Frame times in seconds. Without BRS every bit of an FD frame goes at the nominal rate.
double classic_frame_time_s(unsigned n, bool extended, double bitrate) noexcept;
double fd_frame_time_s(unsigned n, bool extended, bool brs, double bitrate, double data_bitrate) noexcept;

// Classic frames needed for a message of n bytes on classic CAN: one frame when n <= 8, else
// ceil((n - 2) / 6) frames of 8 bytes, each carrying its own 2-byte E2E header (CRC, counter).
unsigned classic_frames_for(unsigned n) noexcept;

struct MessageLoad {
  std::uint32_t id = 0;
  bool extended = false;
  std::string name;
  bool fd = false, brs = false;
  unsigned size = 0;
  bool periodic = false;  // false: event message (GenMsgSendType Event or no cycle time), not summed
  double cycle_ms = 0;
  // The message as the DBC maps it.
  std::uint32_t bits = 0;          // worst-case bits of one frame (FD: nominal + data part)
  std::uint32_t bits_nominal = 0;  // of which at the nominal rate (classic: all)
  double frame_time_s = 0;
  double load = 0;  // fraction of the bus (frame time / cycle time); 0 for event messages
  double min_gap_ms = 0;    // event messages: GenMsgDelayTime (0: none given, not budgeted)
  double event_load = 0;    // event messages: frame time / min gap, their most when sent back to back
  // The same content on classic CAN.
  unsigned classic_frames = 0;
  unsigned classic_frame_bytes = 0;  // bytes of each classic frame
  std::uint32_t classic_bits = 0;    // all classic frames of the message together
  double classic_time_s = 0;
  double classic_load = 0;
};

struct BusLoad {
  double bitrate = 0, data_bitrate = 0;
  std::vector<MessageLoad> messages;  // in DBC order, event messages included
  double load = 0;          // sum over the periodic messages, the map as it is (1.0 = 100 %)
  double classic_load = 0;  // the same content, all classic CAN
  double event_load = 0;    // event messages at their minimum gap (an upper bound: each at its own)
  double worst_case() const noexcept { return load + event_load; }
};

// Throws std::invalid_argument for a non-positive bit rate.
BusLoad compute_bus_load(const Dbc& dbc, double bitrate, double data_bitrate);

}  // namespace exc::protocol
