#include "tools/canlog/log_decode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string_view>
#include <vector>

#include "protocol/dbc_signals.hpp"
#include "protocol/frame_codec.hpp"

namespace exc::canlog {
namespace {

using protocol::Frame;
using protocol::MessageDef;
using protocol::SignalDef;

std::string hex_bytes(const Frame& f) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string s;
  s.reserve(2u * f.len);
  for (std::size_t i = 0; i < f.len && i < f.data.size(); ++i) {
    s += kHex[f.data[i] >> 4];
    s += kHex[f.data[i] & 0xF];
  }
  return s;
}

std::string id_text(const Frame& f) {
  char buf[16];
  const bool wide = (f.flags & protocol::kFrameExtended) != 0;
  std::snprintf(buf, sizeof buf, wide ? "0x%08X" : "0x%03X", static_cast<unsigned>(f.id));
  return buf;
}

// "FD+BRS", "FD", "" (classic); ext and RTR are said separately.
std::string fd_text(std::uint8_t flags) {
  if (!(flags & protocol::kFrameFd)) return {};
  std::string s = "FD";
  if (flags & protocol::kFrameBrs) s += "+BRS";
  if (flags & protocol::kFrameEsi) s += "+ESI";
  return s;
}

// Every flag, for a difference line: "classic", "FD+BRS", "FD ext", "classic RTR", "error".
std::string flags_text(std::uint8_t flags) {
  if (flags & protocol::kFrameError) return "error";
  std::string s = (flags & protocol::kFrameFd) ? fd_text(flags) : "classic";
  if (flags & protocol::kFrameExtended) s += " ext";
  if (flags & protocol::kFrameRtr) s += " RTR";
  return s;
}

bool is_crc(const SignalDef& s) { return s.name == "CRC" && s.start_bit == 0 && (s.length == 8 || s.length == 16); }
bool is_counter(const SignalDef& s) { return s.name == "AliveCounter"; }

// The DBC's own signals first, then the E2E header (CRC, AliveCounter): what a reader looks for first.
std::vector<const SignalDef*> display_order(const MessageDef& m) {
  std::vector<const SignalDef*> out;
  for (const auto& s : m.signals)
    if (!is_crc(s) && !is_counter(s)) out.push_back(&s);
  for (const auto& s : m.signals)
    if (is_crc(s)) out.push_back(&s);
  for (const auto& s : m.signals)
    if (is_counter(s)) out.push_back(&s);
  return out;
}

bool fits(const SignalDef& s, const Frame& f) { return protocol::signal_fits(s, std::min<std::size_t>(f.len, f.data.size())); }

std::span<const std::uint8_t> payload(const Frame& f) { return {f.data.data(), std::min<std::size_t>(f.len, f.data.size())}; }

// Whether the frame carries the signal: multiplexed ones only under their switch's value.
bool carried(const MessageDef& m, const SignalDef& s, const Frame& f) { return protocol::signal_present(m, s, payload(f)); }

// The raw value, and as text: the integer, or a float signal's IEEE value in full.
struct Raw {
  protocol::RawValue v;
  double value() const { return v.as_double(); }
  bool operator==(const Raw& o) const { return v.u == o.v.u; }  // the same bits
  std::string text() const {
    if (!v.is_float) return v.is_signed ? std::to_string(v.i) : std::to_string(v.u);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v.f);
    return buf;
  }
};

Raw raw_of(const SignalDef& sig, const Frame& f) { return {protocol::raw_value(sig, protocol::signal_bits(sig, payload(f)))}; }

// As many decimals as tell one raw step from the next (half a step resolved), trailing zeros
// dropped: 0.25001 for a spool of 1/32767, 12345678 for a pressure of 381 Pa per count.
// A float signal has no raw step: its value in full. A VAL_ label follows the value in quotes.
std::string physical_text(const SignalDef& sig, const Raw& raw) {
  const double v = protocol::physical(sig, raw.v);
  char buf[64];
  const bool integral = std::floor(sig.factor) == sig.factor && std::floor(sig.offset) == sig.offset;
  if (raw.v.is_float) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
  } else if (integral && std::fabs(v) < 9.0e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    const double half_step = std::fabs(sig.factor) / 2;
    int decimals = half_step > 0 ? static_cast<int>(std::ceil(-std::log10(half_step))) : 6;
    decimals = std::clamp(decimals, 0, 15);
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    std::string_view t(buf);
    if (t.find('.') != std::string_view::npos) {
      std::size_t end = t.size();
      while (end > 0 && t[end - 1] == '0') --end;
      if (end > 0 && t[end - 1] == '.') --end;
      buf[end] = '\0';
    }
  }
  std::string s = buf;
  if (s == "-0") s = "0";
  if (!sig.unit.empty()) s += " " + sig.unit;
  if (const char* label = protocol::value_label(sig, raw.v)) s += std::string(" \"") + label + "\"";
  return s;
}

// A CRC field as hex, as wide as the field (P01: 8 bits, P05: 16 bits).
std::string crc_text(std::uint64_t v, unsigned bits) {
  char buf[8];
  if (bits == 16)
    std::snprintf(buf, sizeof buf, "0x%04X", static_cast<unsigned>(v & 0xFFFF));
  else
    std::snprintf(buf, sizeof buf, "0x%02X", static_cast<unsigned>(v & 0xFF));
  return buf;
}

const char* const kErrorClassNames[] = {"tx-timeout", "lost-arbitration", "controller", "protocol", "transceiver",
                                        "no-ack",     "bus-off",          "bus-error",  "restarted", "counters"};
// linux/can/error.h data[1] for CAN_ERR_CRTL.
const char* const kControllerNames[] = {"rx-overflow", "tx-overflow", "rx-warning", "tx-warning",
                                        "rx-passive",  "tx-passive",  "active"};

// Appends `word` to `list`, after `separator` unless the list is empty. Appending in place, not
// `"sep" + std::string(word)`: GCC 12 at -O3 reports a false -Wrestrict on that temporary's insert.
void append_listed(std::string& list, char separator, std::string_view word) {
  if (!list.empty()) list += separator;
  list += word;
}

std::string describe_error_frame(const Frame& f) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%03X", static_cast<unsigned>(f.id));
  std::string s = std::string("error frame ") + buf;
  std::string classes;
  for (unsigned b = 0; b < std::size(kErrorClassNames); ++b)
    if (f.id & (1u << b)) append_listed(classes, '+', kErrorClassNames[b]);
  if ((f.id & 0x4u) && f.len > 1 && f.data[1] != 0) {
    std::string detail;
    for (unsigned b = 0; b < std::size(kControllerNames); ++b)
      if (f.data[1] & (1u << b)) append_listed(detail, ',', kControllerNames[b]);
    if (!detail.empty()) classes += "(" + detail + ")";
  }
  if (!classes.empty()) s += " " + classes;
  s += " [" + std::to_string(f.len) + "]";
  if (f.len) append_listed(s, ' ', hex_bytes(f));
  return s;
}

// The message of the DBC a data frame claims to be, or nullptr.
const MessageDef* message_of(const protocol::Dbc& dbc, const Frame& f) {
  if (f.error()) return nullptr;
  return dbc.find_id(f.id, (f.flags & protocol::kFrameExtended) != 0);
}

std::string head(const Frame& f, const MessageDef* m) {
  std::string s = m ? m->name + " " : std::string();
  s += id_text(f);
  if (f.flags & protocol::kFrameExtended) s += " ext";
  const std::string fd = fd_text(f.flags);
  if (!fd.empty()) s += " " + fd;
  if (f.flags & protocol::kFrameRtr) s += " RTR";
  s += " [" + std::to_string(f.len) + "]";
  return s;
}

}  // namespace

std::vector<SignalText> signal_texts(const MessageDef& m, const Frame& f) {
  std::vector<SignalText> out;
  for (const SignalDef* sig : display_order(m)) {
    if (!fits(*sig, f) || !carried(m, *sig, f)) continue;
    const Raw r = raw_of(*sig, f);
    SignalText t{sig, is_crc(*sig) ? crc_text(r.v.u, sig->length) : physical_text(*sig, r), false};
    if (!is_crc(*sig)) {
      const double v = protocol::physical(*sig, r.v);
      const double tol = std::fabs(sig->factor) / 2;  // the codec's own rounding margin
      t.out_of_range = sig->min < sig->max && (v < sig->min - tol || v > sig->max + tol);
    }
    out.push_back(std::move(t));
  }
  return out;
}

std::string describe_frame(const protocol::Dbc& dbc, const Frame& f) {
  if (f.error()) return describe_error_frame(f);
  const MessageDef* m = message_of(dbc, f);
  std::string s = head(f, m);
  if (f.flags & protocol::kFrameRtr) return s;
  if (!m) {
    if (f.len) append_listed(s, ' ', hex_bytes(f));
    return s;
  }
  const bool fd_ok = f.fd() == m->fd && (!m->fd || ((f.flags & protocol::kFrameBrs) != 0) == m->brs);
  if (!fd_ok || f.len != m->size) {
    std::string want = m->fd ? (m->brs ? "FD+BRS" : "FD") : "classic";
    s += " (DBC: " + std::to_string(m->size) + " bytes " + want + ")";
  }
  for (const SignalText& t : signal_texts(*m, f)) {
    s += " " + t.sig->name + "=" + t.value;
    if (t.out_of_range) s += " (out of range)";
    if (is_crc(*t.sig) && m->e2e_profile != 0 && f.len == m->size && !protocol::e2e_crc_valid(*m, f)) {
      protocol::Frame fixed = f;  // what the CRC should have been: the frame re-protected
      const std::uint16_t counter = m->e2e_profile == 1 ? (f.data[1] & 0x0Fu) : f.data[2];
      protocol::e2e_reprotect(dbc, fixed, counter);
      const std::uint64_t want = m->e2e_profile == 1 ? fixed.data[0] : fixed.data[0] | (fixed.data[1] << 8);
      s += " (bad, expected " + crc_text(want, t.sig->length) + ")";
    }
  }
  std::size_t absent = 0;
  for (const SignalDef& sig : m->signals) absent += fits(sig, f) ? 0 : 1;
  if (absent) s += " (" + std::to_string(absent) + " signal" + (absent > 1 ? "s" : "") + " beyond the data)";
  return s;
}

bool same_frame(const Frame& a, const Frame& b) noexcept {
  if (a.id != b.id || a.flags != b.flags || a.len != b.len) return false;
  const std::size_t n = std::min<std::size_t>(a.len, a.data.size());
  return std::equal(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(n), b.data.begin());
}

std::string describe_difference(const protocol::Dbc& dbc, const Frame& a, const Frame& b) {
  if (same_frame(a, b)) return {};
  const bool ext_a = (a.flags & protocol::kFrameExtended) != 0, ext_b = (b.flags & protocol::kFrameExtended) != 0;
  if (a.id != b.id || ext_a != ext_b || a.error() != b.error()) {
    return "  a: " + describe_frame(dbc, a) + "\n  b: " + describe_frame(dbc, b) + "\n";
  }
  std::string out;
  const MessageDef* m = message_of(dbc, a);
  const bool rtr = (a.flags | b.flags) & protocol::kFrameRtr;
  if (m && !rtr) {
    // The payload bits some signal of the message covers (multiplexed ones whichever is carried).
    std::vector<std::uint8_t> covered(std::max<std::size_t>(a.len, b.len), 0);
    for (const SignalDef* sig : display_order(*m)) {
      if (protocol::signal_fits(*sig, covered.size())) protocol::put_signal_bits(*sig, covered, ~std::uint64_t{0});
      const bool in_a = fits(*sig, a) && carried(*m, *sig, a), in_b = fits(*sig, b) && carried(*m, *sig, b);
      if (!in_a && !in_b) continue;
      const Raw ra = in_a ? raw_of(*sig, a) : Raw{}, rb = in_b ? raw_of(*sig, b) : Raw{};
      if (in_a && in_b && ra == rb) continue;
      auto text = [&](bool in, const Raw& r) {
        if (!in) return std::string("(absent)");
        if (is_crc(*sig)) return crc_text(r.v.u, sig->length);
        return physical_text(*sig, r) + " (raw " + r.text() + ")";
      };
      out += "  " + sig->name + ": " + text(in_a, ra) + " -> " + text(in_b, rb) + "\n";
    }
    bool other = false;
    for (std::size_t bit = 0; bit < 8u * covered.size(); ++bit) {
      const std::size_t byte = bit / 8;
      if ((covered[byte] >> (bit % 8)) & 1u) continue;
      const unsigned va = byte < a.len ? (a.data[byte] >> (bit % 8)) & 1u : 2u;
      const unsigned vb = byte < b.len ? (b.data[byte] >> (bit % 8)) & 1u : 2u;
      if (va != vb) other = true;
    }
    if (other) out += "  bits outside the signals: data " + hex_bytes(a) + " -> " + hex_bytes(b) + "\n";
  } else {
    const std::size_t n = std::min(a.len, b.len);
    const bool data_differs = a.len != b.len || !std::equal(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(n), b.data.begin());
    if (data_differs && !rtr) out += "  data: " + hex_bytes(a) + " -> " + hex_bytes(b) + "\n";
  }
  if (a.flags != b.flags) out += "  flags: " + flags_text(a.flags) + " -> " + flags_text(b.flags) + "\n";
  if (a.len != b.len) out += "  length: " + std::to_string(a.len) + " -> " + std::to_string(b.len) + "\n";
  if (out.empty()) out = "  a: " + describe_frame(dbc, a) + "\n  b: " + describe_frame(dbc, b) + "\n";
  return out;
}

std::string message_name(const protocol::Dbc& dbc, const Frame& f) {
  if (f.error()) return "error frame";
  if (const MessageDef* m = message_of(dbc, f)) return m->name;
  return id_text(f) + ((f.flags & protocol::kFrameExtended) ? " ext" : "");
}

}  // namespace exc::canlog
