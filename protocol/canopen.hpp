#pragma once
// CANopen (CiA 301) as the canopen_cia406 device profile uses it (docs/devices.md): the
// predefined connection set's identifiers, NMT, heartbeat, SYNC, emergencies, and
// expedited SDO transfers (4 data bytes at most). Shared by the ECU (the NMT master and SDO
// client, firmware/devices/) and the plant's device (the SDO server, plant_sim/devices/).
// Frames are built and read here; nothing sends or receives. No allocation, no exceptions.
// config/devices/cia406_encoders.dbc describes the same frames; check_cia406_dbc ties the two.
#include <array>
#include <cstdint>
#include <string>

#include "protocol/can_frame.hpp"
#include "protocol/dbc.hpp"

namespace exc::protocol::canopen {

// The predefined connection set (CiA 301 7.3.5): function code + node id.
inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
constexpr std::uint32_t emcy_id(std::uint8_t node) noexcept { return 0x080u + node; }
constexpr std::uint32_t tpdo1_id(std::uint8_t node) noexcept { return 0x180u + node; }
constexpr std::uint32_t sdo_tx_id(std::uint8_t node) noexcept { return 0x580u + node; }  // server -> client
constexpr std::uint32_t sdo_rx_id(std::uint8_t node) noexcept { return 0x600u + node; }  // client -> server
constexpr std::uint32_t heartbeat_id(std::uint8_t node) noexcept { return 0x700u + node; }
constexpr bool valid_node_id(unsigned node) noexcept { return node >= 1 && node <= 127; }

enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
// The state a heartbeat carries (bit 7, the toggle of node guarding, is not used by heartbeats).
enum class NmtState : std::uint8_t { kBootUp = 0x00, kStopped = 0x04, kOperational = 0x05, kPreOperational = 0x7F };
const char* nmt_state_name(std::uint8_t s) noexcept;  // "operational", ..., "?"

// SDO command bytes (CiA 301 7.2.4.3): expedited download of n = 1..4 bytes, its answer, an
// expedited upload request and answer, and the abort.
constexpr std::uint8_t sdo_download_command(unsigned bytes) noexcept {
  return static_cast<std::uint8_t>(0x23u | ((4u - bytes) << 2));
}
constexpr std::uint8_t sdo_upload_answer_command(unsigned bytes) noexcept {
  return static_cast<std::uint8_t>(0x43u | ((4u - bytes) << 2));
}
inline constexpr std::uint8_t kSdoDownloadDone = 0x60;
inline constexpr std::uint8_t kSdoUploadRequest = 0x40;
inline constexpr std::uint8_t kSdoAbort = 0x80;

// SDO abort codes (CiA 301 7.2.4.3.17) the profile's devices give.
namespace abort_code {
inline constexpr std::uint32_t kTimeout = 0x05040000;
inline constexpr std::uint32_t kUnknownCommand = 0x05040001;
inline constexpr std::uint32_t kUnsupportedAccess = 0x06010000;
inline constexpr std::uint32_t kReadOnly = 0x06010002;
inline constexpr std::uint32_t kNoObject = 0x06020000;
inline constexpr std::uint32_t kNotMappable = 0x06040041;
inline constexpr std::uint32_t kLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kNoSubIndex = 0x06090011;
inline constexpr std::uint32_t kValueRange = 0x06090030;
inline constexpr std::uint32_t kGeneral = 0x08000000;
inline constexpr std::uint32_t kDeviceState = 0x08000022;
}  // namespace abort_code
const char* abort_name(std::uint32_t code) noexcept;  // "object does not exist", ..., "?"

// Emergency error codes (CiA 301 7.2.7.3.2): the communication ones by name, any other by its
// class (the high byte), e.g. 0x8240 "unexpected SYNC data length", 0x5000 "device hardware".
inline constexpr std::uint16_t kEmcySyncLength = 0x8240;
const char* emcy_name(std::uint16_t code) noexcept;

// CiA 301 0x1019, the synchronous counter overflow value, as the profile uses it: 0, so the SYNC
// carries no data. That is every device's default; a consumer whose 0x1019 is 2..240 expects
// the 1-byte SYNC with a counter instead, and answers a 0-byte one with kEmcySyncLength.
inline constexpr std::uint8_t kSyncCounterOverflow = 0;

// One object dictionary entry as an expedited transfer carries it.
struct SdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bytes = 4;  // 1..4
  std::uint32_t value = 0;
};

// Frames (classic CAN, the lengths CiA 301 gives).
Frame nmt_frame(NmtCommand c, std::uint8_t node) noexcept;                        // node 0: all nodes
Frame heartbeat_frame(std::uint8_t node, NmtState s) noexcept;
Frame sync_frame(std::uint8_t counter = 0) noexcept;                              // counter 0: no data byte
Frame sdo_download_frame(std::uint8_t node, const SdoEntry& e) noexcept;          // client -> server
Frame sdo_upload_request_frame(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;
Frame sdo_answer_frame(std::uint8_t node, std::uint8_t command, std::uint16_t index, std::uint8_t sub,
                       std::uint32_t data) noexcept;                              // server -> client
Frame emcy_frame(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept;

// An SDO frame's fields (either direction): command byte, multiplexer, the four data bytes.
struct SdoFields {
  std::uint8_t command = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t data = 0;  // little-endian bytes 4..7 (an abort: the code)
};
// False for a frame that is not 8 classic data bytes (CiA 301: an SDO is always 8).
bool read_sdo(const Frame& f, SdoFields& out) noexcept;
// Bytes an expedited download command carries (1..4), or 0 when it is not one (or "size not
// indicated", which the profile's devices refuse).
unsigned expedited_download_bytes(std::uint8_t command) noexcept;

// The canopen_cia406 profile's frame map for one encoder, from its DBC messages <prefix>_TPDO1,
// _HEARTBEAT, _SDO_RX, _SDO_TX, _EMCY: their identifiers must be the predefined connection
// set of one node id, NMT and SYNC at theirs, the lengths CiA 301 gives, and Position an Intel
// unsigned 32-bit signal at bit 0 (the TPDO1 mapping 0x60040020 the ECU writes). Returns the
// node id, and in counts_per_rev the resolution the DBC's factor gives (2 pi / factor).
// Throws std::invalid_argument naming the message or signal that disagrees (start-up only).
struct Cia406Encoder {
  std::uint8_t node_id = 0;
  std::uint32_t counts_per_rev = 0;
  double offset_rad = 0;  // the Position signal's offset: count 0 is this angle
};
Cia406Encoder check_cia406_dbc(const Dbc& dbc, const std::string& prefix);
// The safety option's SRDO of one encoder, from the same DBC: <prefix>_SRDO and <prefix>_SRDO_INV
// on that node's first SRDO identifiers (0xFF + 2n, 0x100 + 2n), 4 bytes classic each, Position
// as TPDO1's and PositionInverted an Intel unsigned 32-bit signal at bit 0, both of one cycle time
// (GenMsgCycleTime, 1..65535 ms: the refresh time). Throws std::invalid_argument naming the message.
struct Cia406Srdo {
  std::uint32_t normal_id = 0, inverted_id = 0;
  std::uint16_t refresh_ms = 0;
};
Cia406Srdo check_cia406_srdo_dbc(const Dbc& dbc, const std::string& prefix, std::uint8_t node_id);
// Whether a message of that DBC is one of the safety option's (<prefix>_SRDO, <prefix>_SRDO_INV).
inline bool is_srdo_message(const std::string& name) {
  const auto ends = [&](const std::string& tail) {
    return name.size() > tail.size() && name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
  };
  return ends("_SRDO") || ends("_SRDO_INV");
}
// The prefixes of the boom's, the arm's and the bucket's encoder in config/devices/cia406_encoders.dbc.
inline constexpr std::array<const char*, 3> kCia406EncoderPrefixes{"ENC_BOOM", "ENC_ARM", "ENC_BUCKET"};

// A machine with CANopen encoders: CiA 301's SYNC owns 0x080 (a CANopen device answers our
// 6-byte one with an emergency), so the native frame map's SYNC moves to 0x07F. CiA 301 keeps
// that identifier from every CANopen device (0x001..0x07F are restricted), and it wins
// arbitration over 0x080, so the native nodes still hear their SYNC first.
inline constexpr std::uint32_t kNativeSyncIdBesideCanopen = 0x07F;
// Moves the native DBC's SYNC there, in memory; the controller and the plant both do it for such
// a machine. Throws std::invalid_argument when the DBC has no SYNC or 0x07F is taken.
void move_native_sync_for_canopen(Dbc& native);

}  // namespace exc::protocol::canopen
