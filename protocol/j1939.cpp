#include "protocol/j1939.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace exc::protocol::j1939 {

namespace {

Frame extended(std::uint32_t id, std::uint8_t len) noexcept {
  Frame f;
  f.id = id;
  f.len = len;
  f.flags = kFrameExtended;
  for (unsigned k = 0; k < len; ++k) f.data[k] = 0xFF;  // J1939: bytes not used are "not available"
  return f;
}

std::uint8_t flow_byte(double pct) noexcept {
  const double raw = std::round(pct + 125.0);
  return static_cast<std::uint8_t>(raw < 0 ? 0 : raw > 250 ? 250 : raw);
}

[[noreturn]] void refuse(const Dbc& dbc, const std::string& what) {
  throw std::invalid_argument(dbc.source + ": j1939_valve: " + what);
}

const MessageDef& message(const Dbc& dbc, const std::string& name, std::uint8_t size) {
  const MessageDef* m = dbc.find(name);
  if (!m) refuse(dbc, "message " + name + " missing");
  if (!m->extended) refuse(dbc, name + ": a J1939 message needs a 29-bit identifier");
  if (m->fd || m->size != size)
    refuse(dbc, name + ": " + std::to_string(m->size) + (m->fd ? " bytes FD" : " bytes") + ", J1939 gives " +
                    std::to_string(size) + " bytes classic");
  return *m;
}

void expect(const Dbc& dbc, const MessageDef& m, std::uint32_t pgn, std::uint8_t source) {
  const Id id = parse_id(m.id);
  if (id.pgn != pgn || id.source != source || ((pgn >> 8 & 0xFF) < 240 && id.destination != kGlobal)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s: identifier 0x%08X is PGN 0x%04X from 0x%02X, the profile gives PGN 0x%04X from 0x%02X",
                  m.name.c_str(), static_cast<unsigned>(m.id), static_cast<unsigned>(id.pgn), id.source,
                  static_cast<unsigned>(pgn), source);
    refuse(dbc, buf);
  }
}

}  // namespace

std::uint32_t make_id(const Id& id) noexcept {
  std::uint32_t pgn = id.pgn & 0x3FFFFu;
  if ((pgn >> 8 & 0xFFu) < 240) pgn = (pgn & 0x3FF00u) | id.destination;
  return (static_cast<std::uint32_t>(id.priority & 7u) << 26) | (pgn << 8) | id.source;
}

Id parse_id(std::uint32_t can_id) noexcept {
  Id id;
  id.priority = static_cast<std::uint8_t>(can_id >> 26 & 7u);
  id.source = static_cast<std::uint8_t>(can_id);
  std::uint32_t pgn = can_id >> 8 & 0x3FFFFu;
  if ((pgn >> 8 & 0xFFu) < 240) {
    id.destination = static_cast<std::uint8_t>(pgn);
    pgn &= 0x3FF00u;
  }
  id.pgn = pgn;
  return id;
}

std::uint64_t pack_name(const Name& n) noexcept {
  return (static_cast<std::uint64_t>(n.identity & 0x1FFFFFu)) | (static_cast<std::uint64_t>(n.manufacturer & 0x7FFu) << 21) |
         (static_cast<std::uint64_t>(n.ecu_instance & 7u) << 32) | (static_cast<std::uint64_t>(n.function_instance & 0x1Fu) << 35) |
         (static_cast<std::uint64_t>(n.function) << 40) | (static_cast<std::uint64_t>(n.vehicle_system & 0x7Fu) << 49) |
         (static_cast<std::uint64_t>(n.vehicle_system_instance & 0xFu) << 56) |
         (static_cast<std::uint64_t>(n.industry_group & 7u) << 60) | (static_cast<std::uint64_t>(n.arbitrary_address) << 63);
}

Name unpack_name(std::uint64_t v) noexcept {
  Name n;
  n.identity = static_cast<std::uint32_t>(v & 0x1FFFFFu);
  n.manufacturer = static_cast<std::uint16_t>(v >> 21 & 0x7FFu);
  n.ecu_instance = static_cast<std::uint8_t>(v >> 32 & 7u);
  n.function_instance = static_cast<std::uint8_t>(v >> 35 & 0x1Fu);
  n.function = static_cast<std::uint8_t>(v >> 40);
  n.vehicle_system = static_cast<std::uint8_t>(v >> 49 & 0x7Fu);
  n.vehicle_system_instance = static_cast<std::uint8_t>(v >> 56 & 0xFu);
  n.industry_group = static_cast<std::uint8_t>(v >> 60 & 7u);
  n.arbitrary_address = (v >> 63) != 0;
  return n;
}

std::uint8_t message_checksum(std::uint32_t can_id, const std::uint8_t* data7, std::uint8_t counter) noexcept {
  unsigned sum = counter & 0x0Fu;
  for (unsigned k = 0; k < 7; ++k) sum += data7[k];
  for (unsigned k = 0; k < 4; ++k) sum += can_id >> (8 * k) & 0xFFu;
  return static_cast<std::uint8_t>(((sum >> 4) + sum) & 0x0Fu);
}

void protect(Frame& f, std::uint8_t counter) noexcept {
  const std::uint8_t c = counter & 0x0Fu;
  f.data[7] = static_cast<std::uint8_t>(c | message_checksum(f.id, f.data.data(), c) << 4);
}

bool checksum_valid(const Frame& f) noexcept {
  return f.len == 8 && (f.data[7] >> 4) == message_checksum(f.id, f.data.data(), counter_of(f));
}

Check check_protected(const Frame& f, std::int16_t last, std::uint8_t max_delta) noexcept {
  if (f.len != 8) return Check::kLength;
  if (!checksum_valid(f)) return Check::kChecksum;
  if (last < 0) return Check::kOk;
  const unsigned delta = (counter_of(f) - static_cast<unsigned>(last)) & 0x0Fu;
  return delta != 0 && delta <= max_delta ? Check::kOk : Check::kCounter;
}

ValveCommand command_of_spool(double spool) noexcept {
  ValveCommand c;
  const double a = std::fabs(spool);
  const double steps = std::round((a > 1 ? 1 : a) * kFlowFull);
  c.flow = static_cast<std::uint16_t>(steps);
  c.state = c.flow == 0 || !(spool == spool) ? ValveState::kBlocked : spool > 0 ? ValveState::kExtend : ValveState::kRetract;
  if (c.state == ValveState::kBlocked) c.flow = 0;
  return c;
}

double spool_of_command(const ValveCommand& c) noexcept {
  const double mag = static_cast<double>(c.flow > kFlowFull ? kFlowFull : c.flow) / kFlowFull;
  return c.state == ValveState::kExtend ? mag : c.state == ValveState::kRetract ? -mag : 0.0;
}

Frame address_claim_frame(std::uint8_t source, const Name& n) noexcept {
  Frame f = extended(make_id({6, kPgnAddressClaimed, kGlobal, source}), 8);
  const std::uint64_t v = pack_name(n);
  for (unsigned k = 0; k < 8; ++k) f.data[k] = static_cast<std::uint8_t>(v >> (8 * k));
  return f;
}

Frame cannot_claim_frame(const Name& n) noexcept { return address_claim_frame(kNullAddress, n); }

Frame request_frame(std::uint8_t source, std::uint8_t destination, std::uint32_t pgn) noexcept {
  Frame f = extended(make_id({6, kPgnRequest, destination, source}), 3);
  for (unsigned k = 0; k < 3; ++k) f.data[k] = static_cast<std::uint8_t>(pgn >> (8 * k));
  return f;
}

Frame valve_command_frame(std::uint8_t source, unsigned valve, const ValveCommand& c, std::uint8_t counter) noexcept {
  Frame f = extended(make_id({3, pgn_valve_command(valve), kGlobal, source}), 8);
  f.data[0] = static_cast<std::uint8_t>(std::lround(c.flow / 256.0) > 250 ? 250 : std::lround(c.flow / 256.0));  // 0.4 %/bit
  f.data[1] = 0xFD;  // resolution mode 01: extended resolution (bits 1-2), the rest not available
  f.data[2] = static_cast<std::uint8_t>(0x30u | static_cast<unsigned>(c.state));  // fail safe mode 00: block (bits 7-8)
  f.data[3] = static_cast<std::uint8_t>(c.flow);
  f.data[4] = static_cast<std::uint8_t>(c.flow >> 8);
  protect(f, counter);
  return f;
}

Frame valve_status_frame(std::uint8_t source, unsigned valve, const ValveStatus& s, std::uint8_t counter) noexcept {
  Frame f = extended(make_id({3, pgn_valve_estimated_flow(valve), kGlobal, source}), 8);
  f.data[0] = flow_byte(s.extend_flow_pct);
  f.data[1] = flow_byte(s.retract_flow_pct);
  f.data[2] = static_cast<std::uint8_t>(0x0Cu | static_cast<unsigned>(s.state) << 4);  // fail safe mode 00: block
  protect(f, counter);
  return f;
}

ValveCommand read_valve_command(const Frame& f) noexcept {
  ValveCommand c;
  c.state = static_cast<ValveState>(f.data[2] & 0x0Fu);
  c.flow = static_cast<std::uint16_t>(f.data[3] | f.data[4] << 8);
  return c;
}

ValveStatus read_valve_status(const Frame& f) noexcept {
  ValveStatus s;
  s.extend_flow_pct = f.data[0] - 125.0;
  s.retract_flow_pct = f.data[1] - 125.0;
  s.state = static_cast<ValveState>(f.data[2] >> 4);
  return s;
}

J1939Valves check_j1939_dbc(const Dbc& dbc, const std::string (&valves)[3]) {
  J1939Valves out;
  const MessageDef& claim_c = message(dbc, "ADDRESS_CLAIM_CONTROLLER", 8);
  const MessageDef& claim_d = message(dbc, "ADDRESS_CLAIM_DRIVER", 8);
  out.controller = parse_id(claim_c.id).source;
  out.driver = parse_id(claim_d.id).source;
  if (out.controller >= kNullAddress || out.driver >= kNullAddress || out.controller == out.driver)
    refuse(dbc, "the controller's and the driver's addresses must differ and lie in 0..253");
  expect(dbc, claim_c, kPgnAddressClaimed, out.controller);
  expect(dbc, claim_d, kPgnAddressClaimed, out.driver);
  expect(dbc, message(dbc, "CANNOT_CLAIM", 8), kPgnAddressClaimed, kNullAddress);
  expect(dbc, message(dbc, "REQUEST", 3), kPgnRequest, out.controller);
  for (unsigned j = 0; j < 3; ++j) {
    const MessageDef& cmd = message(dbc, valves[j] + "_CMD", 8);
    const Id id = parse_id(cmd.id);
    if (id.pgn < pgn_valve_command(0) || id.pgn > pgn_valve_command(15))
      refuse(dbc, cmd.name + ": PGN is not an auxiliary valve command (0xFE30..0xFE3F)");
    out.valve[j] = id.pgn - pgn_valve_command(0);
    expect(dbc, cmd, pgn_valve_command(out.valve[j]), out.controller);
    expect(dbc, message(dbc, valves[j] + "_STATUS", 8), pgn_valve_estimated_flow(out.valve[j]), out.driver);
  }
  return out;
}

}  // namespace exc::protocol::j1939
