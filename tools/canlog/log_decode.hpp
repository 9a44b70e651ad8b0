#pragma once
// Frames of a log in words, through the frame map: what candiff prints, and what the replay tool
// shows for a frame it did not expect. Tools only (allocates).
#include <string>
#include <vector>

#include "protocol/can_frame.hpp"
#include "protocol/dbc.hpp"

namespace exc::canlog {

// One line, no newline. A message of the DBC:
//   "VALVE_CMD 0x201 FD+BRS [8] Enable=1 Spool1=0.25001 Spool2=-0.1 Spool3=0 CRC=0x3A AliveCounter=7"
// every signal with its physical value (raw * factor + offset, as many decimals as one raw step
// needs) and its unit ("Position=-1.23457 rad"), "(out of range)" after one outside the DBC's
// [min, max]; the E2E CRC last but one, marked "(bad, expected 0x..)" when it does not match; a frame whose format or length disagrees with the DBC says so
// ("(DBC: 8 bytes FD+BRS)") and shows only the signals it holds. Anything else:
//   "0x123 [4] DEADBEEF", "0x1ABCDEF0 ext FD [12] ...", "0x123 RTR [4]",
//   "error frame 0x004 controller [8] 0004000000000000".
std::string describe_frame(const protocol::Dbc& dbc, const protocol::Frame& f);

// One signal of a frame as describe_frame writes it.
struct SignalText {
  const protocol::SignalDef* sig = nullptr;
  std::string value;          // "0.25001", "-1.23457 rad", "3 \"on\"", a CRC in hex ("0x3A")
  bool out_of_range = false;  // outside the DBC's [min, max] by more than half a raw step
};
// The signals a data frame of message m carries, in describe_frame's order (the E2E CRC and the
// alive counter last); a signal beyond a short payload, or on a page the frame is not, is left out.
std::vector<SignalText> signal_texts(const protocol::MessageDef& m, const protocol::Frame& f);

// Same identifier, flags, length and data bytes [0, len); timestamps are not compared.
bool same_frame(const protocol::Frame& a, const protocol::Frame& b) noexcept;

// What differs from a to b, one line per item, each "  ...\n"; empty when same_frame(a, b).
// Same message: each differing signal "  Spool2: 0.25001 (raw 8192) -> 0.25004 (raw 8193)"
// (with the unit), then "  flags: FD+BRS -> FD", "  length: 8 -> 6", and bits no signal covers
// ("  bits outside the signals: data A -> B"). Different identifiers (or one an error frame):
// "  a: <describe_frame a>\n  b: <describe_frame b>\n".
std::string describe_difference(const protocol::Dbc& dbc, const protocol::Frame& a, const protocol::Frame& b);

// "VALVE_CMD" for a message of the DBC, "error frame" for an error frame, else "0x123" ("0x1ABCDEF0
// ext"): the name candiff counts differences under.
std::string message_name(const protocol::Dbc& dbc, const protocol::Frame& f);

}  // namespace exc::canlog
