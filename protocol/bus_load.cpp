// Worst-case bus load from the frame map (sizes, formats and cycle times of the DBC).
#include "protocol/bus_load.hpp"

#include <cmath>
#include <stdexcept>

namespace exc::protocol {

namespace {
constexpr std::uint32_t ceil_div(std::uint32_t a, std::uint32_t b) noexcept { return (a + b - 1) / b; }
}  // namespace

// Davis, Burns, Bril, Lukkien, "Controller Area Network (CAN) schedulability analysis: Refuted,
// revisited and revised", Real-Time Systems 35(3), 2007, eq. (1):
//   C = (g + 8n + 13 + floor((g + 8n - 1) / 4)) bit times,
// g = 34 (11-bit id) or 54 (29-bit id) bits subject to stuffing before the data, 13 bits not
// stuffed (CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 interframe space), and at most one
// stuff bit per 4 bits after the first of the g + 8n stuffed bits. Hence
//   standard: 47 + 8n + floor((34 + 8n - 1) / 4),  extended: 67 + 8n + floor((54 + 8n - 1) / 4).
std::uint32_t classic_frame_bits(unsigned n, bool extended) noexcept {
  const std::uint32_t g = extended ? 54u : 34u;
  const std::uint32_t stuffed = g + 8u * n;
  return stuffed + 13u + (stuffed - 1u) / 4u;
}

// CAN FD frame, field lengths from ISO 11898-1:2015, clause 10.4.2 (FD base/extended format):
//   nominal rate (standard id): 17 bits SOF, 11 id, RRS, IDE, FDF, res, BRS
//                               + floor((17 - 1) / 4) = 4 worst-case dynamic stuff bits
//                               + 13 bits CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS;
//   data rate: 5 + 8n bits ESI, 4 DLC, data
//              + ceil((5 + 8n) / 4) dynamic stuff bits (one per 4 bits: conservative bound)
//              + 4 stuff count (3 Gray-coded bits and parity, clause 10.4.2.6)
//              + CRC 17 (n <= 16) or 21 (n > 16) (clause 10.4.2.6)
//              + ceil((4 + CRC) / 4) fixed stuff bits (one before the stuff count and one after
//                each 4 bits of stuff count and CRC, clause 10.5).
// Extended id (not in the brief's formula, same derivation): the arbitration part is SOF, 11
// base id, SRR, IDE, 18 id extension, RRS, FDF, res, BRS = 36 bits with floor((36 - 1) / 4) = 8
// stuff bits. The split at BRS/CRC delimiter is the bit-rate switch (ISO 11898-1:2015, 10.4.2.4).
FdFrameBits fd_frame_bits(unsigned n, bool extended) noexcept {
  const std::uint32_t arbitration = extended ? 36u : 17u;
  FdFrameBits b;
  b.nominal = arbitration + (arbitration - 1u) / 4u + 13u;
  const std::uint32_t esi_dlc_data = 5u + 8u * n;
  const std::uint32_t crc = n <= 16 ? 17u : 21u;
  b.data = esi_dlc_data + ceil_div(esi_dlc_data, 4u) + 4u + crc + ceil_div(4u + crc, 4u);
  return b;
}

// Time on the wire: bits / bit rate.
double classic_frame_time_s(unsigned n, bool extended, double bitrate) noexcept {
  return static_cast<double>(classic_frame_bits(n, extended)) / bitrate;
}

// With BRS the data phase goes at the data bit rate (ISO 11898-1:2015, 10.4.2.4); without it the
// whole frame goes at the nominal rate.
double fd_frame_time_s(unsigned n, bool extended, bool brs, double bitrate, double data_bitrate) noexcept {
  const FdFrameBits b = fd_frame_bits(n, extended);
  if (!brs) return static_cast<double>(b.total()) / bitrate;
  return static_cast<double>(b.nominal) / bitrate + static_cast<double>(b.data) / data_bitrate;
}

// Segmenting an FD message for classic CAN: each 8-byte frame carries its own 2-byte E2E header
// (CRC, alive counter), leaving 6 bytes of content; the n - 2 content bytes need ceil((n - 2) / 6).
unsigned classic_frames_for(unsigned n) noexcept {
  if (n <= 8) return 1;
  return ceil_div(n - 2u, 6u);
}

// Load of one periodic message = frame time / cycle time; the bus load is the sum (fraction of
// the bus's time, 1.0 = saturated). Event messages have no period and are left out of the sum;
// those with a minimum gap (GenMsgDelayTime) are budgeted apart, as if sent back to back.
BusLoad compute_bus_load(const Dbc& dbc, double bitrate, double data_bitrate) {
  if (!(bitrate > 0) || !std::isfinite(bitrate)) throw std::invalid_argument("bit rate must be positive");
  if (!(data_bitrate > 0) || !std::isfinite(data_bitrate)) throw std::invalid_argument("data bit rate must be positive");
  BusLoad r;
  r.bitrate = bitrate;
  r.data_bitrate = data_bitrate;
  for (const MessageDef& m : dbc.messages) {
    MessageLoad l;
    l.id = m.id;
    l.extended = m.extended;
    l.name = m.name;
    l.fd = m.fd;
    l.brs = m.brs;
    l.size = m.size;
    l.cycle_ms = m.cycle_time_ms;
    l.periodic = !m.event && m.cycle_time_ms > 0;
    if (m.fd) {
      const FdFrameBits b = fd_frame_bits(m.size, m.extended);
      l.bits = b.total();
      l.bits_nominal = m.brs ? b.nominal : b.total();
      l.frame_time_s = fd_frame_time_s(m.size, m.extended, m.brs, bitrate, data_bitrate);
    } else {
      l.bits = l.bits_nominal = classic_frame_bits(m.size, m.extended);
      l.frame_time_s = classic_frame_time_s(m.size, m.extended, bitrate);
    }
    l.classic_frames = classic_frames_for(m.size);
    l.classic_frame_bytes = m.size <= 8 ? m.size : 8u;
    l.classic_bits = l.classic_frames * classic_frame_bits(l.classic_frame_bytes, m.extended);
    l.classic_time_s = static_cast<double>(l.classic_bits) / bitrate;
    if (l.periodic) {
      const double period_s = m.cycle_time_ms * 1e-3;
      l.load = l.frame_time_s / period_s;
      l.classic_load = l.classic_time_s / period_s;
      r.load += l.load;
      r.classic_load += l.classic_load;
    } else if (m.min_gap_ms > 0) {
      l.min_gap_ms = m.min_gap_ms;
      l.event_load = l.frame_time_s / (m.min_gap_ms * 1e-3);
      r.event_load += l.event_load;
    }
    r.messages.push_back(std::move(l));
  }
  return r;
}

}  // namespace exc::protocol
