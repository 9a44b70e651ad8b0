#pragma once
// Reader for the subset of the Vector DBC format the frame map uses (config/excavator.dbc).
// Start-up code: allocates and throws DbcError ("source:line: message") on anything it does not
// accept, so a bad frame map stops the node before it sends a single frame.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace exc::protocol {

struct SignalDef {
  std::string name;
  std::uint16_t start_bit = 0;  // Intel: bit number of the least significant bit
  std::uint8_t length = 0;      // 1..64
  bool little_endian = true;    // always true: Motorola (@0) is refused
  bool is_signed = false;       // two's complement
  double factor = 1, offset = 0, min = 0, max = 0;
  std::string unit;
  std::vector<std::string> receivers;
  std::size_t line = 0;  // line of the SG_ in the source (for later errors)
};

struct MessageDef {
  std::uint32_t id = 0;   // without the extended flag (bit 31 of the DBC id)
  bool extended = false;
  std::string name;
  std::uint8_t size = 0;  // data bytes
  std::string sender;
  std::vector<SignalDef> signals;
  bool fd = false;             // VFrameFormat StandardCAN_FD / ExtendedCAN_FD
  bool brs = false;            // CANFD_BRS
  double cycle_time_ms = 0;    // GenMsgCycleTime; 0 = event
  std::uint16_t e2e_data_id = 0;  // E2E_DataID
  std::uint8_t e2e_profile = 0;   // E2E_Profile: 0 none, 1 AUTOSAR profile 01, 5 profile 05
  bool event = false;          // GenMsgSendType Event
  double min_gap_ms = 0;       // GenMsgDelayTime: the least time between two frames of an event message (0: none given)
  std::size_t line = 0;        // line of the BO_ in the source

  const SignalDef* find(std::string_view signal_name) const;
};

struct Dbc {
  std::string source;   // file name or the name given to parse_dbc
  std::string version;  // VERSION string
  std::vector<std::string> nodes;
  std::vector<MessageDef> messages;
  double bitrate = 1e6, data_bitrate = 5e6;  // global Baudrate, BaudrateCANFD (bit/s)

  const MessageDef* find(std::string_view name) const;
  const MessageDef* find_id(std::uint32_t id, bool extended = false) const;
};

class DbcError : public std::runtime_error {
 public:
  // what() is "source:line: message" ("source: message" for line 0, i.e. no line).
  DbcError(const std::string& source, std::size_t line, const std::string& message);
  const std::string& source() const noexcept { return source_; }
  std::size_t line() const noexcept { return line_; }
  const std::string& message() const noexcept { return message_; }

 private:
  std::string source_;
  std::size_t line_;
  std::string message_;
};

Dbc parse_dbc(std::string_view text, const std::string& source_name);
Dbc load_dbc(const std::string& path);

}  // namespace exc::protocol
