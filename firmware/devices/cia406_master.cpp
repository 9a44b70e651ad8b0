#include "firmware/devices/cia406_master.hpp"

#include "firmware/devices/text_out.hpp"
#include "protocol/canopen_safety.hpp"

namespace exc::devices {

namespace co = protocol::canopen;

namespace {
SrdoConsumer::Config consumer_config(const Cia406Master::Config& c) noexcept {
  return {c.srdo.normal_id, c.srdo.inverted_id, co::kSrdoPositionBytes, c.srdo_sct_us, c.srdo_srvt_us};
}
std::uint32_t le32(const std::uint8_t* b) noexcept {
  return static_cast<std::uint32_t>(b[0] | b[1] << 8 | b[2] << 16) | static_cast<std::uint32_t>(b[3]) << 24;
}
}  // namespace

Cia406Master::Cia406Master(const Config& c) noexcept
    : cfg_(c),
      signature_(co::srdo_signature(co::cia406_srdo_config(c.node_id, c.srdo.refresh_ms))),
      srdo_(consumer_config(c)) {}

const char* Cia406Master::state_name(State s) noexcept {
  switch (s) {
    case State::kIdle: return "idle";
    case State::kAwaitBootUp: return "awaiting boot-up";
    case State::kConfiguring: return "configuring";
    case State::kStarting: return "starting";
    case State::kOperational: return "operational";
    case State::kFailed: return "failed";
  }
  return "?";
}

const char* Cia406Master::failure_name(Failure f) noexcept {
  switch (f) {
    case Failure::kNone: return "none";
    case Failure::kNoBootUp: return "no boot-up after the reset";
    case Failure::kSdoTimeout: return "SDO transfer not answered";
    case Failure::kSdoAbort: return "SDO transfer aborted";
    case Failure::kSdoBadAnswer: return "SDO answer for another object or command";
    case Failure::kStayedPreOperational: return "did not become operational after NMT start";
    case Failure::kHeartbeatLost: return "heartbeat lost";
    case Failure::kLeftOperational: return "left the operational state";
    case Failure::kRestarted: return "restarted (boot-up)";
    case Failure::kBadPdoLength: return "TPDO1 of the wrong length";
    case Failure::kEmergency: return "emergency message";
    case Failure::kSrdoNotValid: return "SRDO configuration not valid";
    case Failure::kSrdoSignature: return "SRDO configuration signature not the expected one";
    case Failure::kSrdoFailed: return "SRDO failed";
    case Failure::kSrdoMismatch: return "SRDO position disagrees with TPDO1's";
  }
  return "?";
}

co::SdoEntry Cia406Master::entry(const Step& s) const noexcept {
  std::uint32_t v = s.constant;
  switch (s.value) {
    case Value::kConst: break;
    case Value::kCountsPerRev: v = cfg_.counts_per_rev; break;
    case Value::kTpdoInvalid: v = 0x80000000u | co::tpdo1_id(cfg_.node_id); break;
    case Value::kTpdoValid: v = co::tpdo1_id(cfg_.node_id); break;
    case Value::kSyncWindow: v = cfg_.sync_window_us; break;
    case Value::kHeartbeat: v = cfg_.heartbeat_ms; break;
  }
  return {s.index, s.sub, s.bytes, v};
}

std::uint32_t Cia406Master::expected(const Upload& u) const noexcept {
  return u.check == Check::kSrdoValid ? co::kSrdoConfigurationValid : signature_;
}

void Cia406Master::start(std::int64_t t_us) noexcept {
  srdo_ = SrdoConsumer(consumer_config(cfg_));
  srdo_pairs_seen_ = 0;
  have_last_ = have_at_normal_ = false;
  state_ = State::kAwaitBootUp;
  failure_ = Failure::kNone;
  step_ = 0;
  failed_step_ = kNoStep;
  abort_code_ = 0;
  window_ = have_position_ = doubled_ = false;
  deadline_us_ = t_us + cfg_.boot_timeout_us;
  send(co::nmt_frame(co::NmtCommand::kResetCommunication, cfg_.node_id));
}

bool Cia406Master::owns(const protocol::Frame& f) const noexcept {
  if (f.error() || (f.flags & protocol::kFrameExtended)) return false;
  const std::uint8_t n = cfg_.node_id;
  return f.id == co::heartbeat_id(n) || f.id == co::sdo_tx_id(n) || f.id == co::tpdo1_id(n) || f.id == co::emcy_id(n) ||
         (has_srdo() && srdo_.owns(f));
}

void Cia406Master::on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept {
  if (!owns(f)) return;
  if (f.fd() || (f.flags & protocol::kFrameRtr)) {  // CiA 301 frames are classic data frames
    ++n_.refused;
    return;
  }
  const std::uint8_t n = cfg_.node_id;
  if (f.id == co::heartbeat_id(n)) {
    if (f.len != 1) {
      ++n_.refused;
      return;
    }
    ++n_.heartbeats;
    on_heartbeat(f.data[0] & 0x7Fu, t_us);
  } else if (f.id == co::sdo_tx_id(n)) {
    on_sdo_answer(f, t_us);
  } else if (f.id == co::tpdo1_id(n)) {
    on_tpdo(f, t_us);
  } else if (has_srdo() && srdo_.owns(f)) {
    on_srdo(f, t_us);
  } else {  // EMCY: error code 0 is "error reset or no error"
    if (f.len != 8) {
      ++n_.refused;
      return;
    }
    const auto code = static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8);
    if (code != 0 && state_ != State::kFailed && state_ != State::kIdle) {
      emcy_code_ = code;
      fail(Failure::kEmergency, t_us);
    }
  }
}

void Cia406Master::on_heartbeat(std::uint8_t s, std::int64_t t_us) noexcept {
  last_state_ = s;
  const auto st = static_cast<co::NmtState>(s);
  switch (state_) {
    case State::kAwaitBootUp:
      // Heartbeats from before the reset may still come: only the boot-up counts.
      if (st != co::NmtState::kBootUp) return;
      state_ = State::kConfiguring;
      step_ = 0;
      send_step(t_us);
      return;
    case State::kConfiguring:
    case State::kStarting:
      if (st == co::NmtState::kBootUp) return fail(Failure::kRestarted, t_us);
      if (state_ == State::kStarting && st == co::NmtState::kOperational) operational(t_us);
      return;
    case State::kOperational:
      if (st == co::NmtState::kBootUp) return fail(Failure::kRestarted, t_us);
      if (st != co::NmtState::kOperational) return fail(Failure::kLeftOperational, t_us);
      last_heartbeat_us_ = t_us;
      return;
    case State::kIdle:
    case State::kFailed: ++n_.unexpected; return;
  }
}

void Cia406Master::operational(std::int64_t t_us) noexcept {
  state_ = State::kOperational;
  last_heartbeat_us_ = t_us;
  if (has_srdo()) srdo_.start(t_us);
}

void Cia406Master::on_sdo_answer(const protocol::Frame& f, std::int64_t t_us) noexcept {
  co::SdoFields a;
  if (!co::read_sdo(f, a)) {
    ++n_.refused;
    return;
  }
  if (state_ != State::kConfiguring) {
    ++n_.unexpected;
    return;
  }
  const bool upload = step_ >= kStartupSteps.size();
  const std::uint16_t index = upload ? kSrdoUploads[step_ - kStartupSteps.size()].index : kStartupSteps[step_].index;
  const std::uint8_t sub = upload ? kSrdoUploads[step_ - kStartupSteps.size()].sub : kStartupSteps[step_].sub;
  if (a.index != index || a.sub != sub) return fail(Failure::kSdoBadAnswer, t_us);
  if (a.command == co::kSdoAbort) {
    abort_code_ = a.data;
    return fail(Failure::kSdoAbort, t_us);
  }
  if (upload) on_upload_answer(a, t_us);
  else if (a.command != co::kSdoDownloadDone) fail(Failure::kSdoBadAnswer, t_us);
  if (state_ == State::kFailed) return;
  if (++step_ < steps()) return send_step(t_us);
  state_ = State::kStarting;
  deadline_us_ = t_us + cfg_.start_timeout_us;
  send(co::nmt_frame(co::NmtCommand::kStart, cfg_.node_id));
}

// An expedited upload's answer (0x43 | (4 - n) << 2): its n bytes must be what the check expects.
void Cia406Master::on_upload_answer(const co::SdoFields& a, std::int64_t t_us) noexcept {
  if ((a.command & 0xF3u) != 0x43u) return fail(Failure::kSdoBadAnswer, t_us);
  const unsigned bytes = 4u - ((a.command >> 2) & 0x3u);
  read_value_ = bytes == 4 ? a.data : a.data & ((1u << (8 * bytes)) - 1);
  const Upload& u = kSrdoUploads[step_ - kStartupSteps.size()];
  if (read_value_ != expected(u))
    fail(u.check == Check::kSrdoValid ? Failure::kSrdoNotValid : Failure::kSrdoSignature, t_us);
}

// SRDO 1's frames: the consumer's checks, then each new valid pair against the last TPDO1.
void Cia406Master::on_srdo(const protocol::Frame& f, std::int64_t t_us) noexcept {
  if (state_ != State::kOperational) {
    ++n_.unexpected;
    return;
  }
  if (f.id == cfg_.srdo.normal_id) {  // the tolerance holds for a TPDO1 of this window or the last
    counts_at_normal_ = last_counts_;
    have_at_normal_ = have_last_ && syncs_since_tpdo_ <= 1;
  }
  srdo_.on_frame(f, t_us);
  if (srdo_.state() == SrdoConsumer::State::kFailed) return fail(Failure::kSrdoFailed, t_us);
  if (srdo_.counters().pairs == srdo_pairs_seen_) return;
  srdo_pairs_seen_ = srdo_.counters().pairs;
  std::array<std::uint8_t, 8> v{};
  std::int64_t at_us = 0;
  if (!srdo_.value(v, at_us)) return;
  if (!have_at_normal_) {
    ++n_.srdo_unchecked;
    return;
  }
  const std::uint32_t srdo_counts = le32(v.data());
  const std::uint32_t tpdo = counts_at_normal_;
  const std::uint32_t d = srdo_counts >= tpdo ? srdo_counts - tpdo : tpdo - srdo_counts;
  const std::uint32_t wrapped = srdo_counts < cfg_.counts_per_rev ? std::min(d, cfg_.counts_per_rev - d) : d;
  if (wrapped > cfg_.srdo_tolerance_counts) {
    read_value_ = srdo_counts;
    fail(Failure::kSrdoMismatch, t_us);
  }
}

void Cia406Master::on_tpdo(const protocol::Frame& f, std::int64_t t_us) noexcept {
  if (state_ != State::kOperational) {
    ++n_.unexpected;
    return;
  }
  if (f.len != 4) {
    ++n_.refused;
    return fail(Failure::kBadPdoLength, t_us);
  }
  if (!window_ || t_us - sync_us_ > static_cast<std::int64_t>(cfg_.sync_window_us) || t_us < sync_us_) {
    ++n_.late;
    return;
  }
  if (have_position_ || doubled_) {  // a second sender, or a repetition: neither is trusted
    if (!doubled_) ++n_.doubled;
    doubled_ = true;
    have_position_ = false;
    return;
  }
  const std::uint32_t counts = static_cast<std::uint32_t>(f.data[0] | f.data[1] << 8 | f.data[2] << 16) |
                               static_cast<std::uint32_t>(f.data[3]) << 24;
  if (counts >= cfg_.counts_per_rev) {  // beyond the measuring range written to 0x6002: not a position
    ++n_.refused;
    return;
  }
  counts_ = last_counts_ = counts;
  have_position_ = have_last_ = true;
  syncs_since_tpdo_ = 0;
  ++n_.positions;
}

void Cia406Master::on_sync(std::int64_t t_us) noexcept {
  sync_us_ = t_us;
  if (syncs_since_tpdo_ < 0xFFFFu) ++syncs_since_tpdo_;
  window_ = true;
  have_position_ = doubled_ = false;
}

void Cia406Master::tick(std::int64_t t_us) noexcept {
  switch (state_) {
    case State::kAwaitBootUp:
      if (t_us >= deadline_us_) fail(Failure::kNoBootUp, t_us);
      return;
    case State::kConfiguring:
      if (t_us >= deadline_us_) fail(Failure::kSdoTimeout, t_us);
      return;
    case State::kStarting:
      if (t_us >= deadline_us_) fail(Failure::kStayedPreOperational, t_us);
      return;
    case State::kOperational:
      if (t_us - last_heartbeat_us_ > cfg_.heartbeat_timeout_us) return fail(Failure::kHeartbeatLost, t_us);
      if (!has_srdo()) return;
      srdo_.tick(t_us);
      if (srdo_.state() == SrdoConsumer::State::kFailed) fail(Failure::kSrdoFailed, t_us);
      return;
    case State::kIdle:
    case State::kFailed: return;
  }
}

bool Cia406Master::next_frame(protocol::Frame& out) noexcept {
  if (!out_pending_) return false;
  out = out_;
  out_pending_ = false;
  return true;
}

bool Cia406Master::position(std::uint32_t& counts) const noexcept {
  if (state_ != State::kOperational || !have_position_) return false;
  counts = counts_;
  return true;
}

void Cia406Master::fail(Failure f, std::int64_t t_us) noexcept {
  if (state_ == State::kConfiguring) failed_step_ = step_;
  state_ = State::kFailed;
  failure_ = f;
  failed_at_us_ = t_us;
  have_position_ = false;
  out_pending_ = false;  // nothing more goes to a failed device
}

void Cia406Master::send(const protocol::Frame& f) noexcept {
  out_ = f;
  out_pending_ = true;
}

void Cia406Master::send_step(std::int64_t t_us) noexcept {
  deadline_us_ = t_us + cfg_.sdo_timeout_us;
  if (step_ < kStartupSteps.size()) return send(co::sdo_download_frame(cfg_.node_id, entry(kStartupSteps[step_])));
  const Upload& u = kSrdoUploads[step_ - kStartupSteps.size()];
  send(co::sdo_upload_request_frame(cfg_.node_id, u.index, u.sub));
}

void Cia406Master::describe(std::span<char> out) const noexcept {
  TextOut text(out);
  text.add("node 0x%02X: %s, %s", cfg_.node_id, state_name(state_), failure_name(failure_));
  if (failure_ == Failure::kSdoAbort) text.add(" 0x%08X (%s)", abort_code_, co::abort_name(abort_code_));
  if (failure_ == Failure::kLeftOperational) text.add(" (heartbeat says %s)", co::nmt_state_name(last_state_));
  if (failure_ == Failure::kEmergency) text.add(" (error code 0x%04X: %s)", emcy_code_, co::emcy_name(emcy_code_));
  if (failure_ == Failure::kSrdoFailed) text.add(" (%s)", SrdoConsumer::failure_name(srdo_.failure()));
  if (failure_ == Failure::kSrdoMismatch)
    text.add(" (SRDO %u counts, TPDO1 %u, at most %u apart)", read_value_, counts_at_normal_,
             cfg_.srdo_tolerance_counts);
  if (failed_step_ < kStartupSteps.size()) {
    const co::SdoEntry e = entry(kStartupSteps[failed_step_]);
    text.add(" writing 0x%04X:%02X = %u", e.index, e.sub, e.value);
  } else if (failed_step_ < steps()) {
    const Upload& u = kSrdoUploads[failed_step_ - kStartupSteps.size()];
    text.add(" reading 0x%04X:%02X", u.index, u.sub);
    if (failure_ == Failure::kSrdoNotValid || failure_ == Failure::kSrdoSignature)
      text.add(" = 0x%X, expected 0x%X", read_value_, expected(u));
  }
  if (state_ == State::kFailed) text.add(" at %.6f s", static_cast<double>(failed_at_us_) * 1e-6);
}

}  // namespace exc::devices
