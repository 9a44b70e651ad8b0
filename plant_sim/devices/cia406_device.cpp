#include "plant_sim/devices/cia406_device.hpp"

#include <initializer_list>

#include "protocol/canopen_safety.hpp"

namespace exc::plant {

namespace co = protocol::canopen;
namespace ac = protocol::canopen::abort_code;

namespace {
constexpr std::uint32_t kDeviceType = 0x00010196;  // CiA 406, single-turn absolute rotary encoder
constexpr std::uint32_t kVendorId = 0x0000E4C5;    // not a registered vendor: the bench's
constexpr std::uint8_t kErrorRegisterCommunication = 0x10;
}  // namespace

namespace {
SrdoProducer::Config producer_config(const Cia406Device::Config& c) noexcept {
  return {c.node_id, co::srdo_normal_id(c.node_id), co::srdo_inverted_id(c.node_id), co::kSrdoPositionBytes,
          static_cast<std::int64_t>(c.srdo_refresh_ms) * 1000, c.misbehave.srdo};
}
}  // namespace

Cia406Device::Cia406Device(const Config& c) noexcept
    : cfg_(c),
      srdo_config_(co::cia406_srdo_config(c.node_id, c.srdo_refresh_ms)),
      srdo_signature_(co::srdo_signature(srdo_config_)),
      srdo_(producer_config(c)) {
  reset_communication();
}

void Cia406Device::set_position_counts(std::uint32_t counts) noexcept {
  position_ = counts;
  const std::uint32_t v = position_ % counts_per_rev_;
  const std::array<std::uint8_t, 4> le{static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
                                       static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 24)};
  srdo_.set_data(le);
}

void Cia406Device::enter(co::NmtState s, std::int64_t t_us) noexcept {
  const bool was = state_ == co::NmtState::kOperational;
  state_ = s;
  const bool is = s == co::NmtState::kOperational;
  if (is && !was && cfg_.srdo && !cfg_.misbehave.srdo_not_valid) srdo_.start(t_us);
  if (!is) srdo_.stop();
}

void Cia406Device::reset_communication() noexcept {
  heartbeat_ms_ = 0;
  sync_window_us_ = 0;
  sync_overflow_ = cfg_.misbehave.saved_sync_overflow;
  sync_length_error_ = false;
  tpdo_cob_ = co::tpdo1_id(cfg_.node_id);
  transmission_ = 1;
  mapped_ = 1;
  mapping_ = 0x60040020;
}

void Cia406Device::power_on(std::int64_t t_us) noexcept {
  powered_ = !cfg_.misbehave.silent;
  booted_ = false;
  boot_at_us_ = t_us + cfg_.boot_time_us;
}

void Cia406Device::boot(std::int64_t t_us) noexcept {
  booted_ = true;
  enter(co::NmtState::kPreOperational, t_us);
  push(co::heartbeat_frame(cfg_.node_id, co::NmtState::kBootUp));
  next_heartbeat_us_ = t_us + heartbeat_ms_ * 1000;
}

void Cia406Device::tick(std::int64_t t_us) noexcept {
  if (!powered_) return;
  if (cfg_.misbehave.restart_us >= 0 && t_us >= cfg_.misbehave.restart_us && booted_) {
    cfg_.misbehave.restart_us = -1;  // once
    reset_communication();
    srdo_.stop();
    booted_ = false;
    boot_at_us_ = t_us + cfg_.boot_time_us;
  }
  if (!booted_) {
    if (t_us >= boot_at_us_) boot(t_us);
    return;
  }
  const bool stopped = cfg_.misbehave.heartbeat_stops_us >= 0 && t_us >= cfg_.misbehave.heartbeat_stops_us;
  if (heartbeat_ms_ > 0 && t_us >= next_heartbeat_us_ && !stopped) {
    push(co::heartbeat_frame(cfg_.node_id, state_));
    next_heartbeat_us_ += heartbeat_ms_ * 1000;
    if (next_heartbeat_us_ <= t_us) next_heartbeat_us_ = t_us + heartbeat_ms_ * 1000;
  }
  srdo_.tick(t_us);
  for (protocol::Frame f; srdo_.next_frame(f);) push(f);
}

void Cia406Device::on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept {
  if (!booted_ || f.error() || f.fd() || (f.flags & (protocol::kFrameExtended | protocol::kFrameRtr))) return;
  if (f.id == co::kNmtId) on_nmt(f, t_us);
  else if (f.id == co::kSyncId) on_sync(f);
  else if (f.id == co::sdo_rx_id(cfg_.node_id) && state_ != co::NmtState::kStopped) on_sdo(f);
}

void Cia406Device::on_nmt(const protocol::Frame& f, std::int64_t t_us) noexcept {
  if (f.len != 2 || (f.data[1] != 0 && f.data[1] != cfg_.node_id)) return;
  switch (static_cast<co::NmtCommand>(f.data[0])) {
    case co::NmtCommand::kStart:
      if (!cfg_.misbehave.stay_pre_operational) enter(co::NmtState::kOperational, t_us);
      break;
    case co::NmtCommand::kStop: enter(co::NmtState::kStopped, t_us); break;
    case co::NmtCommand::kEnterPreOperational: enter(co::NmtState::kPreOperational, t_us); break;
    case co::NmtCommand::kResetNode:  // the application's objects too: here, the scaling
      operating_ = 0;
      counts_per_rev_ = total_range_ = 1u << 13;
      [[fallthrough]];
    case co::NmtCommand::kResetCommunication:
      reset_communication();
      srdo_.stop();
      booted_ = false;
      boot_at_us_ = t_us + cfg_.boot_time_us;
      break;
  }
}

void Cia406Device::on_sync(const protocol::Frame& f) noexcept {
  ++syncs_;
  if (f.len != (sync_overflow_ ? 1 : 0)) {  // CiA 301: 0 bytes, or 1 (the counter) when 0x1019 > 0
    ++sync_length_errors_;
    if (!sync_length_error_) {
      sync_length_error_ = true;
      ++emcy_;
      push(co::emcy_frame(cfg_.node_id, co::kEmcySyncLength, kErrorRegisterCommunication));
    }
    return;
  }
  if (state_ != co::NmtState::kOperational || !tpdo_valid() || transmission_ != 1 || mapped_ != 1) return;
  protocol::Frame p;
  p.id = tpdo_cob_ & 0x7FFu;
  p.len = cfg_.misbehave.pdo_length;
  const std::uint32_t v = position_ % counts_per_rev_;
  for (unsigned k = 0; k < 4 && k < p.len; ++k) p.data[k] = static_cast<std::uint8_t>(v >> (8 * k));
  push(p);
}

void Cia406Device::on_sdo(const protocol::Frame& f) noexcept {
  co::SdoFields q;
  if (!co::read_sdo(f, q)) return;  // CiA 301: not 8 bytes is not an SDO
  const std::uint8_t n = cfg_.node_id;
  if (q.command == co::kSdoUploadRequest) {
    std::uint32_t v = 0;
    const std::uint32_t err = read(q.index, q.sub, v);
    push(err ? co::sdo_answer_frame(n, co::kSdoAbort, q.index, q.sub, err)
             : co::sdo_answer_frame(n, co::sdo_upload_answer_command(4), q.index, q.sub, v));
    return;
  }
  const unsigned bytes = co::expedited_download_bytes(q.command);
  const std::uint32_t err = !bytes                                 ? ac::kUnknownCommand
                            : cfg_.misbehave.abort_index == q.index ? cfg_.misbehave.abort_code
                                                                    : write(q.index, q.sub, bytes, q.data);
  push(err ? co::sdo_answer_frame(n, co::kSdoAbort, q.index, q.sub, err)
           : co::sdo_answer_frame(n, co::kSdoDownloadDone, q.index, q.sub, 0));
}

std::uint32_t Cia406Device::write(std::uint16_t index, std::uint8_t sub, unsigned bytes, std::uint32_t v) noexcept {
  const auto want = [&](unsigned b, std::uint8_t s) -> std::uint32_t {
    if (sub != s) return ac::kNoSubIndex;
    return bytes == b ? 0 : ac::kLengthMismatch;
  };
  std::uint32_t e = 0;
  const std::uint32_t masked = bytes == 4 ? v : v & ((1u << (8 * bytes)) - 1);
  if (cfg_.srdo && index >= 0x1301 && index <= 0x13FF) {  // the safety tool's, not the ECU's
    std::uint32_t unused = 0;
    return read_safety(index, sub, unused) == ac::kNoObject ? ac::kNoObject : ac::kReadOnly;
  }
  switch (index) {
    case 0x1000:
    case 0x1018:
    case 0x6004: return ac::kReadOnly;
    case 0x1007:
      if ((e = want(4, 0))) return e;
      sync_window_us_ = masked;
      return 0;
    case 0x1017:
      if ((e = want(2, 0))) return e;
      heartbeat_ms_ = static_cast<std::uint16_t>(masked);
      return 0;
    case 0x1019:  // CiA 301: 1 and 241..255 are reserved
      if ((e = want(1, 0))) return e;
      if (masked == 1 || masked > 240) return ac::kValueRange;
      sync_overflow_ = static_cast<std::uint8_t>(masked);
      return 0;
    case 0x1800:
      if (sub == 1) {
        if (bytes != 4) return ac::kLengthMismatch;
        if ((masked & 0x7FFu) != co::tpdo1_id(cfg_.node_id)) return ac::kValueRange;  // the predefined set only
        tpdo_cob_ = masked;
        return 0;
      }
      if ((e = want(1, 2))) return e;
      if (masked != 1) return ac::kValueRange;  // this encoder sends TPDO1 on every SYNC only
      transmission_ = static_cast<std::uint8_t>(masked);
      return 0;
    case 0x1A00:
      if (tpdo_valid()) return ac::kDeviceState;  // CiA 301: invalidate the PDO first
      if (sub == 0) {
        if (bytes != 1) return ac::kLengthMismatch;
        if (masked > 1) return ac::kValueRange;
        mapped_ = static_cast<std::uint8_t>(masked);
        return 0;
      }
      if ((e = want(4, 1))) return e;
      if (mapped_ != 0) return ac::kDeviceState;  // the count must be 0 while mapping
      if (masked != 0x60040020) return ac::kNotMappable;
      mapping_ = masked;
      return 0;
    case 0x6000:
      if ((e = want(2, 0))) return e;
      operating_ = static_cast<std::uint16_t>(masked);
      return 0;
    case 0x6001:
      if ((e = want(4, 0))) return e;
      if (masked == 0 || masked > 0x80000000u) return ac::kValueRange;
      counts_per_rev_ = masked;
      return 0;
    case 0x6002:
      if ((e = want(4, 0))) return e;
      if (masked != counts_per_rev_) return ac::kValueRange;  // single turn
      total_range_ = masked;
      return 0;
    default: return ac::kNoObject;
  }
}

std::uint32_t Cia406Device::read(std::uint16_t index, std::uint8_t sub, std::uint32_t& v) const noexcept {
  const auto at = [&](std::uint8_t s, std::uint32_t value) -> std::uint32_t {
    if (sub != s) return ac::kNoSubIndex;
    v = value;
    return 0;
  };
  switch (index) {
    case 0x1000: return at(0, kDeviceType);
    case 0x1007: return at(0, sync_window_us_);
    case 0x1017: return at(0, heartbeat_ms_);
    case 0x1018: return at(1, kVendorId);
    case 0x1019: return at(0, sync_overflow_);
    case 0x1800: return sub == 2 ? at(2, transmission_) : at(1, tpdo_cob_);
    case 0x1A00: return sub == 0 ? at(0, mapped_) : at(1, mapping_);
    case 0x6000: return at(0, operating_);
    case 0x6001: return at(0, counts_per_rev_);
    case 0x6002: return at(0, total_range_);
    case 0x6004: return at(0, position_ % counts_per_rev_);
    default: return cfg_.srdo ? read_safety(index, sub, v) : ac::kNoObject;
  }
}

std::uint32_t Cia406Device::read_safety(std::uint16_t index, std::uint8_t sub, std::uint32_t& v) const noexcept {
  const co::SrdoConfig& c = srdo_config_;
  const auto pick = [&](std::initializer_list<std::uint32_t> subs) -> std::uint32_t {
    if (sub >= subs.size()) return ac::kNoSubIndex;
    v = *(subs.begin() + sub);
    return 0;
  };
  switch (index) {
    case 0x1301:
      return pick({6, static_cast<std::uint32_t>(c.direction), c.sct_ms, c.srvt_ms, co::kSrdoTransmissionType,
                   c.cob_normal, c.cob_inverted});
    case 0x1381: return pick({c.mapped, c.mapping[0], c.mapping[1]});
    case 0x13FE:
      return pick({cfg_.misbehave.srdo_not_valid ? 0u : static_cast<std::uint32_t>(co::kSrdoConfigurationValid)});
    case 0x13FF: return pick({1, srdo_signature_});
    default: return ac::kNoObject;
  }
}

}  // namespace exc::plant
