#pragma once
// Any DBC's signals in a payload: both byte orders, integer and IEEE float signals, and which
// signals a multiplexed frame carries. For the tools (log decoder, candiff, the view) and the
// DBC reader's checks; the loop's codec has its own fixed plans (frame_codec.hpp), which bind
// only what this file calls Intel integers.
// Each function is bit by bit, O(length); none allocates except decode_message.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "protocol/dbc.hpp"

namespace exc::protocol {

// Where a signal lies. Intel: bit numbers first..last (bit b of byte k is 8k + b), least
// significant first. Motorola: positions first..last in the payload read as one big-endian bit
// stream (position 0 is bit 7 of byte 0), most significant first. Either way `last` must be
// below 8 x the payload's bytes.
struct BitSpan {
  unsigned first = 0, last = 0;
};
BitSpan bit_span(const SignalDef& s) noexcept;
bool signal_fits(const SignalDef& s, std::size_t payload_bytes) noexcept;

// The signal's bits as an unsigned number (the low `length` bits), and back; every other bit
// of the payload is kept. Precondition: signal_fits.
std::uint64_t signal_bits(const SignalDef& s, std::span<const std::uint8_t> data) noexcept;
void put_signal_bits(const SignalDef& s, std::span<std::uint8_t> data, std::uint64_t bits) noexcept;

// The raw value of those bits. `u` always holds the bits; `i` the two's-complement value of a
// signed signal, `f` the IEEE value of a float one. Integers are kept exact (a 64-bit one is not
// rounded to a double); as_double() is for display and arithmetic.
struct RawValue {
  bool is_float = false, is_signed = false;
  std::int64_t i = 0;   // is_signed
  std::uint64_t u = 0;  // the bits, always
  double f = 0;         // is_float
  double as_double() const noexcept { return is_float ? f : is_signed ? static_cast<double>(i) : static_cast<double>(u); }
};
RawValue raw_value(const SignalDef& s, std::uint64_t bits) noexcept;
double physical(const SignalDef& s, const RawValue& raw) noexcept;  // raw x factor + offset

// The VAL_ label of a raw value, or nullptr (float signals have none).
const char* value_label(const SignalDef& s, const RawValue& raw) noexcept;

// The bits that carry a physical value: the nearest raw step, as the bit field holds it (an
// integer out of the field's range saturates to it; a float is converted). False for NaN.
bool bits_of_physical(const SignalDef& s, double value, std::uint64_t& bits) noexcept;

// Whether a frame of message m with this payload carries signal s: always for a signal that is
// not multiplexed; else when its switch reads a value in its ranges and the switch itself is
// carried (extended multiplexing nests). False when a switch of the chain lies beyond a short
// payload; s itself need not fit (the caller asks signal_fits for that).
bool signal_present(const MessageDef& m, const SignalDef& s, std::span<const std::uint8_t> data) noexcept;

struct DecodedSignal {
  const SignalDef* sig = nullptr;
  RawValue raw;
  double value = 0;            // physical
  const char* label = nullptr;  // its VAL_ label, if it has one
};
// The signals a frame carries, in the DBC's order. On a short payload, a signal is left out when
// it or a switch it hangs from lies beyond it (the caller compares the length with the DBC's).
std::vector<DecodedSignal> decode_message(const MessageDef& m, std::span<const std::uint8_t> data);

}  // namespace exc::protocol
