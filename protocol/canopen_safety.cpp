#include "protocol/canopen_safety.hpp"

#include "protocol/frame_codec.hpp"

#include <algorithm>

namespace exc::protocol::canopen {

namespace {

std::uint16_t crc_le(std::uint16_t crc, std::uint32_t v, unsigned bytes) noexcept {
  std::array<std::uint8_t, 4> b{};
  for (unsigned k = 0; k < bytes; ++k) b[k] = static_cast<std::uint8_t>(v >> (8 * k));
  return crc16_ccitt(std::span<const std::uint8_t>(b.data(), bytes), crc);
}

Frame classic(std::uint32_t id, std::span<const std::uint8_t> data, bool invert) noexcept {
  Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(std::min<std::size_t>(data.size(), 8));
  for (std::size_t k = 0; k < f.len; ++k) f.data[k] = static_cast<std::uint8_t>(invert ? ~data[k] : data[k]);
  return f;
}

}  // namespace

std::uint16_t crc16_ccitt(std::span<const std::uint8_t> data, std::uint16_t crc) noexcept {
  return crc16_ccitt_from(crc, data.data(), data.size());
}

std::uint16_t srdo_signature(const SrdoConfig& c) noexcept {
  std::uint16_t crc = crc_le(0, static_cast<std::uint8_t>(c.direction), 1);
  crc = crc_le(crc, c.sct_ms, 2);
  crc = crc_le(crc, c.srvt_ms, 1);
  crc = crc_le(crc, c.cob_normal, 4);
  crc = crc_le(crc, c.cob_inverted, 4);
  crc = crc_le(crc, c.mapped, 1);
  for (std::size_t i = 0; i < c.mapped && i < c.mapping.size(); ++i) {
    crc = crc_le(crc, static_cast<std::uint32_t>(i + 1), 1);
    crc = crc_le(crc, c.mapping[i], 4);
  }
  return crc;
}

SrdoConfig cia406_srdo_config(std::uint8_t node, std::uint16_t refresh_ms) noexcept {
  SrdoConfig c;
  c.direction = SrdoDirection::kTransmit;
  c.sct_ms = refresh_ms;
  c.srvt_ms = 0;
  c.cob_normal = srdo_normal_id(node);
  c.cob_inverted = srdo_inverted_id(node);
  c.mapped = 2;
  c.mapping[0] = kSrdoPositionEntry;
  c.mapping[1] = kSrdoInvertedPositionEntry;
  return c;
}

Frame srdo_normal_frame(std::uint32_t id, std::span<const std::uint8_t> data) noexcept { return classic(id, data, false); }
Frame srdo_inverted_frame(std::uint32_t id, std::span<const std::uint8_t> data) noexcept { return classic(id, data, true); }

bool srdo_is_inverse(const Frame& normal, const Frame& inverted) noexcept {
  if (normal.len != inverted.len || normal.len == 0 || normal.len > 8) return false;
  for (std::size_t k = 0; k < normal.len; ++k)
    if (static_cast<std::uint8_t>(~normal.data[k]) != inverted.data[k]) return false;
  return true;
}

}  // namespace exc::protocol::canopen
