#include "protocol/dbc_signals.hpp"

#include <bit>
#include <cmath>

namespace exc::protocol {

namespace {

// Payload bit of a signal's k-th value bit (k = 0 the least significant): (byte, bit in byte).
struct BitAt {
  unsigned byte, bit;
};
BitAt bit_at(const SignalDef& s, unsigned k) noexcept {
  if (s.little_endian) {
    const unsigned n = s.start_bit + k;
    return {n / 8, n % 8};
  }
  const unsigned pos = bit_span(s).last - k;  // big-endian stream position, MSB first
  return {pos / 8, 7 - pos % 8};
}

std::uint64_t low_mask(unsigned length) noexcept { return length >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << length) - 1; }

}  // namespace

BitSpan bit_span(const SignalDef& s) noexcept {
  if (s.little_endian) return {s.start_bit, static_cast<unsigned>(s.start_bit) + s.length - 1u};
  const unsigned msb = 8u * (s.start_bit / 8u) + 7u - s.start_bit % 8u;
  return {msb, msb + s.length - 1u};
}

bool signal_fits(const SignalDef& s, std::size_t payload_bytes) noexcept {
  return s.length >= 1 && s.length <= 64 && bit_span(s).last < 8u * payload_bytes;
}

std::uint64_t signal_bits(const SignalDef& s, std::span<const std::uint8_t> data) noexcept {
  std::uint64_t v = 0;
  for (unsigned k = 0; k < s.length; ++k) {
    const BitAt b = bit_at(s, k);
    v |= static_cast<std::uint64_t>((data[b.byte] >> b.bit) & 1u) << k;
  }
  return v;
}

void put_signal_bits(const SignalDef& s, std::span<std::uint8_t> data, std::uint64_t bits) noexcept {
  for (unsigned k = 0; k < s.length; ++k) {
    const BitAt b = bit_at(s, k);
    const auto one = static_cast<std::uint8_t>(1u << b.bit);
    data[b.byte] = static_cast<std::uint8_t>(((bits >> k) & 1u) ? data[b.byte] | one : data[b.byte] & ~one);
  }
}

RawValue raw_value(const SignalDef& s, std::uint64_t bits) noexcept {
  RawValue r;
  r.u = bits & low_mask(s.length);
  if (s.type == SignalType::kFloat32) {
    r.is_float = true;
    r.f = std::bit_cast<float>(static_cast<std::uint32_t>(r.u));
  } else if (s.type == SignalType::kFloat64) {
    r.is_float = true;
    r.f = std::bit_cast<double>(r.u);
  } else if (s.is_signed) {
    r.is_signed = true;
    const unsigned shift = 64u - s.length;
    r.i = static_cast<std::int64_t>(r.u << shift) >> shift;
  }
  return r;
}

const char* value_label(const SignalDef& s, const RawValue& raw) noexcept {
  if (raw.is_float) return nullptr;
  // A label's value is the raw value as written: signed, or a 64-bit unsigned one's bits.
  const std::uint64_t bits = raw.is_signed ? static_cast<std::uint64_t>(raw.i) : raw.u;
  for (const ValueLabel& l : s.values)
    if (static_cast<std::uint64_t>(l.value) == bits) return l.label.c_str();
  return nullptr;
}

double physical(const SignalDef& s, const RawValue& raw) noexcept { return raw.as_double() * s.factor + s.offset; }

bool bits_of_physical(const SignalDef& s, double value, std::uint64_t& bits) noexcept {
  if (std::isnan(value)) return false;
  const double raw = (value - s.offset) / s.factor;
  if (s.type == SignalType::kFloat32) {
    bits = std::bit_cast<std::uint32_t>(static_cast<float>(raw));
    return true;
  }
  if (s.type == SignalType::kFloat64) {
    bits = std::bit_cast<std::uint64_t>(raw);
    return true;
  }
  const double r = std::round(raw);
  if (s.is_signed) {
    const double hi = std::ldexp(1.0, s.length - 1);  // 2^(n-1): the field holds -hi .. hi - 1
    const std::int64_t v = r >= hi ? static_cast<std::int64_t>(low_mask(s.length - 1u))
                           : r <= -hi ? -static_cast<std::int64_t>(low_mask(s.length - 1u)) - 1
                                      : static_cast<std::int64_t>(r);
    bits = static_cast<std::uint64_t>(v) & low_mask(s.length);
  } else {
    const double hi = std::ldexp(1.0, s.length);
    bits = r <= 0 ? 0 : r >= hi ? low_mask(s.length) : static_cast<std::uint64_t>(r);
  }
  return true;
}

bool signal_present(const MessageDef& m, const SignalDef& s, std::span<const std::uint8_t> data) noexcept {
  const SignalDef* cur = &s;
  // The reader refuses cycles; the bound keeps a hand-made MessageDef from looping.
  for (std::size_t depth = 0; cur->multiplexed() && depth <= m.signals.size(); ++depth) {
    if (cur->mux_switch >= m.signals.size()) return false;
    const SignalDef& sw = m.signals[cur->mux_switch];
    if (!signal_fits(sw, data.size())) return false;  // a short frame: its page cannot be told
    const std::uint64_t v = raw_value(sw, signal_bits(sw, data)).u;
    bool in = false;
    for (const MuxRange& r : cur->mux_ranges) in = in || (v >= r.lo && v <= r.hi);
    if (!in) return false;
    cur = &sw;
  }
  return !cur->multiplexed();
}

std::vector<DecodedSignal> decode_message(const MessageDef& m, std::span<const std::uint8_t> data) {
  std::vector<DecodedSignal> out;
  for (const SignalDef& s : m.signals) {
    if (!signal_fits(s, data.size()) || !signal_present(m, s, data)) continue;
    DecodedSignal d;
    d.sig = &s;
    d.raw = raw_value(s, signal_bits(s, data));
    d.value = physical(s, d.raw);
    d.label = value_label(s, d.raw);
    out.push_back(d);
  }
  return out;
}

}  // namespace exc::protocol
