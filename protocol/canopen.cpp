#include "protocol/canopen.hpp"

#include "protocol/canopen_safety.hpp"

#include <cmath>
#include <stdexcept>

namespace exc::protocol::canopen {

namespace {

Frame classic(std::uint32_t id, std::uint8_t len) noexcept {
  Frame f;
  f.id = id;
  f.len = len;
  return f;
}

void put_u16(Frame& f, unsigned at, std::uint16_t v) noexcept {
  f.data[at] = static_cast<std::uint8_t>(v);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}

void put_u32(Frame& f, unsigned at, std::uint32_t v) noexcept {
  for (unsigned k = 0; k < 4; ++k) f.data[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
}

Frame sdo(std::uint32_t id, std::uint8_t command, std::uint16_t index, std::uint8_t sub, std::uint32_t data) noexcept {
  Frame f = classic(id, 8);
  f.data[0] = command;
  put_u16(f, 1, index);
  f.data[3] = sub;
  put_u32(f, 4, data);
  return f;
}

[[noreturn]] void refuse(const Dbc& dbc, const std::string& what) {
  throw std::invalid_argument(dbc.source + ": canopen_cia406: " + what);
}

const MessageDef& message(const Dbc& dbc, const std::string& name, std::uint32_t id, std::uint8_t size) {
  const MessageDef* m = dbc.find(name);
  if (!m) refuse(dbc, "message " + name + " missing");
  if (m->id != id || m->extended)
    refuse(dbc, name + ": identifier " + std::to_string(m->id) + ", the predefined connection set gives " +
                    std::to_string(id));
  if (m->fd || m->size != size)
    refuse(dbc, name + ": " + std::to_string(m->size) + (m->fd ? " bytes FD" : " bytes") + ", CiA 301 gives " +
                    std::to_string(size) + " bytes classic");
  return *m;
}

}  // namespace

const char* nmt_state_name(std::uint8_t s) noexcept {
  switch (static_cast<NmtState>(s)) {
    case NmtState::kBootUp: return "boot-up";
    case NmtState::kStopped: return "stopped";
    case NmtState::kOperational: return "operational";
    case NmtState::kPreOperational: return "pre-operational";
  }
  return "?";
}

const char* abort_name(std::uint32_t code) noexcept {
  switch (code) {
    case abort_code::kTimeout: return "SDO protocol timed out";
    case abort_code::kUnknownCommand: return "command specifier not valid or unknown";
    case abort_code::kUnsupportedAccess: return "unsupported access to an object";
    case abort_code::kReadOnly: return "attempt to write a read only object";
    case abort_code::kNoObject: return "object does not exist in the object dictionary";
    case abort_code::kNotMappable: return "object cannot be mapped to the PDO";
    case abort_code::kLengthMismatch: return "data type does not match, length of service parameter does not match";
    case abort_code::kNoSubIndex: return "sub-index does not exist";
    case abort_code::kValueRange: return "invalid value for parameter";
    case abort_code::kGeneral: return "general error";
    case abort_code::kDeviceState: return "data cannot be transferred or stored because of the present device state";
    default: return "?";
  }
}

const char* emcy_name(std::uint16_t code) noexcept {
  switch (code) {
    case 0x0000: return "error reset or no error";
    case 0x8110: return "CAN overrun (objects lost)";
    case 0x8120: return "CAN in error passive mode";
    case 0x8130: return "life guard or heartbeat error";
    case 0x8140: return "recovered from bus off";
    case 0x8150: return "CAN-ID collision";
    case 0x8210: return "PDO not processed due to length error";
    case 0x8220: return "PDO length exceeded";
    case 0x8230: return "DAM MPDO not processed, destination object not available";
    case kEmcySyncLength: return "unexpected SYNC data length";
    case 0x8250: return "RPDO timeout";
    default: break;
  }
  switch (code >> 12) {  // the classes CiA 301 names by their first digit
    case 0x1: return "generic error";
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x5: return "device hardware";
    case 0x6: return "device software";
    case 0x7: return "additional modules";
    case 0x8: return (code >> 8) == 0x81 ? "communication" : (code >> 8) == 0x82 ? "protocol error" : "monitoring";
    case 0x9: return "external error";
    case 0xF: return (code >> 8) == 0xF0 ? "additional functions" : (code >> 8) == 0xFF ? "device specific" : "?";
    default: return "?";
  }
}

Frame nmt_frame(NmtCommand c, std::uint8_t node) noexcept {
  Frame f = classic(kNmtId, 2);
  f.data[0] = static_cast<std::uint8_t>(c);
  f.data[1] = node;
  return f;
}

Frame heartbeat_frame(std::uint8_t node, NmtState s) noexcept {
  Frame f = classic(heartbeat_id(node), 1);
  f.data[0] = static_cast<std::uint8_t>(s);
  return f;
}

Frame sync_frame(std::uint8_t counter) noexcept {
  Frame f = classic(kSyncId, counter ? 1 : 0);
  f.data[0] = counter;
  return f;
}

Frame sdo_download_frame(std::uint8_t node, const SdoEntry& e) noexcept {
  return sdo(sdo_rx_id(node), sdo_download_command(e.bytes), e.index, e.sub, e.value);
}

Frame sdo_upload_request_frame(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  return sdo(sdo_rx_id(node), kSdoUploadRequest, index, sub, 0);
}

Frame sdo_answer_frame(std::uint8_t node, std::uint8_t command, std::uint16_t index, std::uint8_t sub,
                       std::uint32_t data) noexcept {
  return sdo(sdo_tx_id(node), command, index, sub, data);
}

Frame emcy_frame(std::uint8_t node, std::uint16_t error_code, std::uint8_t error_register) noexcept {
  Frame f = classic(emcy_id(node), 8);
  put_u16(f, 0, error_code);
  f.data[2] = error_register;
  return f;
}

bool read_sdo(const Frame& f, SdoFields& out) noexcept {
  if (f.len != 8 || f.fd() || f.error() || (f.flags & kFrameRtr) || (f.flags & kFrameExtended)) return false;
  out.command = f.data[0];
  out.index = static_cast<std::uint16_t>(f.data[1] | f.data[2] << 8);
  out.sub = f.data[3];
  out.data = 0;
  for (unsigned k = 0; k < 4; ++k) out.data |= static_cast<std::uint32_t>(f.data[4 + k]) << (8 * k);
  return true;
}

unsigned expedited_download_bytes(std::uint8_t command) noexcept {
  // 001x nnes: download initiate; e = 1 expedited, s = 1 size indicated, n = 4 - bytes.
  if ((command & 0xF3u) != 0x23u) return 0;
  return 4u - ((command >> 2) & 0x3u);
}

Cia406Encoder check_cia406_dbc(const Dbc& dbc, const std::string& prefix) {
  const MessageDef* tpdo = dbc.find(prefix + "_TPDO1");
  if (!tpdo) refuse(dbc, "message " + prefix + "_TPDO1 missing");
  if (tpdo->id <= 0x180 || tpdo->id > 0x180 + 127)
    refuse(dbc, tpdo->name + ": identifier " + std::to_string(tpdo->id) + " is no TPDO1 of the predefined set (0x181..0x1FF)");
  const auto node = static_cast<std::uint8_t>(tpdo->id - 0x180);
  message(dbc, prefix + "_TPDO1", tpdo1_id(node), 4);
  message(dbc, prefix + "_HEARTBEAT", heartbeat_id(node), 1);
  message(dbc, prefix + "_SDO_RX", sdo_rx_id(node), 8);
  message(dbc, prefix + "_SDO_TX", sdo_tx_id(node), 8);
  message(dbc, prefix + "_EMCY", emcy_id(node), 8);
  message(dbc, "NMT", kNmtId, 2);
  if (const MessageDef* sync = dbc.find("SYNC"); sync && sync->size != 0 && !kSyncCounterOverflow)
    refuse(dbc, "SYNC: " + std::to_string(sync->size) +
                    " bytes; the profile's SYNC carries no counter (0x1019 = 0, every device's default)");
  message(dbc, "SYNC", kSyncId, kSyncCounterOverflow ? 1 : 0);
  const SignalDef* pos = tpdo->find("Position");
  if (!pos) refuse(dbc, tpdo->name + ": signal Position missing");
  if (pos->start_bit != 0 || pos->length != 32 || !pos->little_endian || pos->is_signed ||
      pos->type != SignalType::kInteger || pos->multiplexed())
    refuse(dbc, tpdo->name + ".Position: must be 0|32@1+ (the mapping 0x60040020, an Unsigned32 position value)");
  const double counts = 2 * M_PI / pos->factor;
  const double whole = std::round(counts);
  if (!(pos->factor > 0) || std::fabs(counts - whole) > 1e-6 * whole || whole < 2 || whole > 4294967295.0)
    refuse(dbc, tpdo->name + ".Position: factor " + std::to_string(pos->factor) +
                    " is not 2 pi over a whole number of counts per revolution");
  return {node, static_cast<std::uint32_t>(whole), pos->offset};
}

Cia406Srdo check_cia406_srdo_dbc(const Dbc& dbc, const std::string& prefix, std::uint8_t node_id) {
  if (!valid_srdo_node_id(node_id))
    refuse(dbc, prefix + ": node id " + std::to_string(node_id) + " has no SRDO identifiers (1..64)");
  const MessageDef& n = message(dbc, prefix + "_SRDO", srdo_normal_id(node_id), kSrdoPositionBytes);
  const MessageDef& i = message(dbc, prefix + "_SRDO_INV", srdo_inverted_id(node_id), kSrdoPositionBytes);
  const auto word_at_0 = [&](const MessageDef& m, const char* name) {
    const SignalDef* s = m.find(name);
    if (!s) refuse(dbc, m.name + ": signal " + name + " missing");
    if (s->start_bit != 0 || s->length != 32 || !s->little_endian || s->is_signed || s->type != SignalType::kInteger ||
        s->multiplexed())
      refuse(dbc, m.name + "." + name + ": must be 0|32@1+ (the SRDO mapping's 32-bit entry)");
  };
  word_at_0(n, "Position");
  word_at_0(i, "PositionInverted");
  if (const MessageDef* tpdo = dbc.find(prefix + "_TPDO1")) {
    const SignalDef* a = n.find("Position");
    const SignalDef* b = tpdo->find("Position");
    if (b && (a->factor != b->factor || a->offset != b->offset))
      refuse(dbc, n.name + ".Position: scaled otherwise than " + tpdo->name + ".Position (the same position value)");
  }
  const double refresh = n.cycle_time_ms;
  if (!(refresh >= 1 && refresh <= 65535) || std::round(refresh) != refresh || i.cycle_time_ms != refresh)
    refuse(dbc, n.name + ": GenMsgCycleTime " + std::to_string(n.cycle_time_ms) + " and " + i.name + "'s " +
                    std::to_string(i.cycle_time_ms) + ": an SRDO's refresh time is one whole 1..65535 ms for both");
  return {n.id, i.id, static_cast<std::uint16_t>(refresh)};
}

void move_native_sync_for_canopen(Dbc& native) {
  MessageDef* sync = nullptr;
  for (MessageDef& m : native.messages) {
    if (m.name == "SYNC") sync = &m;
    else if (!m.extended && m.id == kNativeSyncIdBesideCanopen)
      throw std::invalid_argument(native.source + ": " + m.name + " has 0x07F, where a machine with CANopen encoders puts SYNC");
  }
  if (!sync) throw std::invalid_argument(native.source + ": no SYNC message");
  sync->id = kNativeSyncIdBesideCanopen;
}

}  // namespace exc::protocol::canopen
