#pragma once
// CANopen Safety (EN 50325-5, formerly CiA 304) as the canopen_cia406 profile's safety option
// uses it (docs/devices.md): a safety-related data object (SRDO) is two classic frames, the data
// and its bitwise inverse, on two identifiers. The producer sends the pair every refresh time;
// the consumer needs a valid pair within its safeguard cycle time (SCT), and each inverted frame
// within the SRDO validation time (SRVT) of its normal one. A CRC-16 signature (0x13FF) and a
// valid flag (0x13FE) protect the configuration. Frames are built and read here; nothing sends
// or receives. No allocation, no exceptions.
#include <array>
#include <cstdint>
#include <span>

#include "protocol/can_frame.hpp"

namespace exc::protocol::canopen {

// The default identifiers of a node's first SRDO (node ids 1..64, 0x101..0x180): the normal
// frame's is odd, the inverted frame's the next, even one.
constexpr bool valid_srdo_node_id(unsigned node) noexcept { return node >= 1 && node <= 64; }
constexpr std::uint32_t srdo_normal_id(std::uint8_t node) noexcept { return 0x0FFu + 2u * node; }
constexpr std::uint32_t srdo_inverted_id(std::uint8_t node) noexcept { return 0x100u + 2u * node; }

inline constexpr std::uint8_t kSrdoConfigurationValid = 0xA5;  // 0x13FE: the configuration is valid
inline constexpr std::uint8_t kSrdoTransmissionType = 254;     // 0x1301:04, the only one allowed
inline constexpr std::size_t kSrdoMaxMapped = 16;              // entries: 8 pairs of one byte
enum class SrdoDirection : std::uint8_t { kNone = 0, kTransmit = 1, kReceive = 2 };

// One SRDO's communication parameters (0x1301 + n - 1) and mapping (0x1381 + n - 1). The mapping's
// entries alternate: each normal object (index << 16 | sub << 8 | bits), then its inverted one.
struct SrdoConfig {
  SrdoDirection direction = SrdoDirection::kTransmit;  // sub 1
  std::uint16_t sct_ms = 0;  // sub 2: the refresh time (producer) or the SCT (consumer)
  std::uint8_t srvt_ms = 0;  // sub 3: the SRVT (consumer; the producer's is reserved)
  std::uint32_t cob_normal = 0, cob_inverted = 0;  // subs 5 and 6
  std::uint8_t mapped = 0;                         // 0x1381:00, even
  std::array<std::uint32_t, kSrdoMaxMapped> mapping{};
};

// CRC-16-CCITT: polynomial 0x1021, not reflected, no final XOR, from `crc` (0 for a signature).
std::uint16_t crc16_ccitt(std::span<const std::uint8_t> data, std::uint16_t crc) noexcept;
// The safety configuration signature of one SRDO (0x13FF, its sub-index): the CRC from 0 over,
// each little-endian as the object dictionary holds it, the direction, SCT, SRVT, both COB-IDs,
// the mapped count, then per entry its sub-index and value (the order CANopenNode checks).
std::uint16_t srdo_signature(const SrdoConfig& c) noexcept;

// The canopen_cia406 profile's safety option: the encoder's SRDO 1 maps the position value
// (0x6004, 32 bits) and its complement (0x2004, the encoder's inverted position, a manufacturer's
// object), sent every refresh time on the node's default identifiers.
inline constexpr std::uint32_t kSrdoPositionEntry = 0x60040020;
inline constexpr std::uint32_t kSrdoInvertedPositionEntry = 0x20040020;
inline constexpr std::uint8_t kSrdoPositionBytes = 4;
// That SRDO's parameters as the encoder holds them (direction transmit, the refresh time in sub
// 2, sub 3 reserved: 0): what its signature 0x13FF:01 is computed over.
SrdoConfig cia406_srdo_config(std::uint8_t node, std::uint16_t refresh_ms) noexcept;

// The pair's frames: classic, data.size() (1..8) bytes; the inverted one carries each byte's
// complement.
Frame srdo_normal_frame(std::uint32_t id, std::span<const std::uint8_t> data) noexcept;
Frame srdo_inverted_frame(std::uint32_t id, std::span<const std::uint8_t> data) noexcept;
// Same length, and each byte of `inverted` the complement of `normal`'s.
bool srdo_is_inverse(const Frame& normal, const Frame& inverted) noexcept;

}  // namespace exc::protocol::canopen
