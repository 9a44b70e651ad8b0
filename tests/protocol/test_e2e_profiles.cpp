// The frame map's two AUTOSAR E2E profiles against published known answers, an independent
// bitwise reference, and their error detection: every 1-, 2- and 3-bit error of every P05 frame
// of the map is caught (Hamming distance >= 4), while the old scheme (CRC-8 J1850 in byte 0 of
// every frame) lets a 3-bit error through that flips the sign of a spool command.
// The weight-4 counts asserted here are the ones tools/safety/residual_error.py computes by the
// MacWilliams identity for the same frames (tests/protocol/CMakeLists.txt runs both).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "tests/protocol/samples.hpp"

namespace {

using namespace exc::protocol;
namespace smp = exc::protocol::samples;

const Dbc& project_dbc() {
  static const Dbc dbc = load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  return dbc;
}

std::string hex(const Frame& f) {
  static const char* d = "0123456789ABCDEF";
  std::string s;
  for (std::size_t i = 0; i < f.len; ++i) {
    if (i) s += ' ';
    s += d[f.data[i] >> 4];
    s += d[f.data[i] & 15];
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// An independent reference: CRCs one bit at a time, straight from the profiles' definitions
// (not the codec's tables).

std::uint32_t ref_crc(unsigned width, std::uint32_t poly, std::uint32_t init, const std::vector<std::uint8_t>& bytes) {
  const std::uint32_t top = 1u << (width - 1), mask = (width == 32 ? 0xFFFFFFFFu : (1u << width) - 1);
  std::uint32_t crc = init;
  for (std::uint8_t b : bytes)
    for (int i = 7; i >= 0; --i) {
      const bool in = ((b >> i) & 1u) != 0, fb = (crc & top) != 0;
      crc = (crc << 1) & mask;
      if (in != fb) crc ^= poly;
    }
  return crc;
}
// P01 (data ID mode both): CRC-8 0x1D, start 0x00, no final XOR, over ID low, ID high, bytes 1..n-1.
std::uint8_t ref_p01(std::uint16_t id, const std::uint8_t* p, std::size_t n) {
  std::vector<std::uint8_t> in{static_cast<std::uint8_t>(id & 0xFF), static_cast<std::uint8_t>(id >> 8)};
  in.insert(in.end(), p + 1, p + n);
  return static_cast<std::uint8_t>(ref_crc(8, 0x1D, 0x00, in));
}
// P05 (offset 0): CRC-16 0x1021, start 0xFFFF, over bytes 2..n-1, ID low, ID high.
std::uint16_t ref_p05(std::uint16_t id, const std::uint8_t* p, std::size_t n) {
  std::vector<std::uint8_t> in(p + 2, p + n);
  in.push_back(static_cast<std::uint8_t>(id & 0xFF));
  in.push_back(static_cast<std::uint8_t>(id >> 8));
  return static_cast<std::uint16_t>(ref_crc(16, 0x1021, 0xFFFF, in));
}
// The scheme before the change: CRC-8 SAE J1850 (start 0xFF, final XOR 0xFF) over ID low, ID
// high, bytes 1..n-1, in byte 0, on every frame.
std::uint8_t old_crc(std::uint16_t id, const std::uint8_t* p, std::size_t n) {
  std::vector<std::uint8_t> in{static_cast<std::uint8_t>(id & 0xFF), static_cast<std::uint8_t>(id >> 8)};
  in.insert(in.end(), p + 1, p + n);
  return crc8_sae_j1850(in.data(), in.size());
}

void flip(Frame& f, unsigned bit) { f.data[bit / 8] = static_cast<std::uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8))); }

// ---------------------------------------------------------------------------------------------
// Known answers

TEST(E2eProfiles, CrcCheckValues) {
  const auto* check = reinterpret_cast<const std::uint8_t*>("123456789");
  EXPECT_EQ(crc8_sae_j1850(check, 9), 0x4B);      // CRC-8/SAE-J1850 catalogue check value
  EXPECT_EQ(crc16_ccitt_false(check, 9), 0x29B1);  // CRC-16/CCITT-FALSE catalogue check value
  const std::vector<std::uint8_t> v(check, check + 9);
  EXPECT_EQ(ref_crc(8, 0x1D, 0xFF, v) ^ 0xFF, 0x4Bu);
  EXPECT_EQ(ref_crc(16, 0x1021, 0xFFFF, v), 0x29B1u);
}

// A copy of the project DBC with one message's size and data ID set to an example's, so that the
// codec itself (encode: header, counter, CRC) produces the example's frames.
Dbc with_message(const char* name, std::uint8_t size, std::uint16_t data_id) {
  Dbc d = project_dbc();
  auto* m = const_cast<MessageDef*>(d.find(name));
  m->size = size;
  m->e2e_data_id = data_id;
  return d;
}

// AUTOSAR_PRS_E2EProtocol (R20-11), 6.3.5 E2E Profile 1 Protocol Examples: DataIDMode BOTH,
// DataID 0x123, CRCOffset 0, CounterOffset 8, DataLength 64, all data 0.
TEST(E2eProfiles, P01ReproducesTheAutosarProtocolExample) {
  const std::uint8_t want[2][8] = {{0xCC, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00},   // counter 0
                                   {0x91, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}};  // counter 1
  const Dbc dbc = with_message("OPERATOR_CMD", 8, 0x123);
  FrameCodec tx(dbc), rx(dbc);
  for (int c = 0; c < 2; ++c) {
    SCOPED_TRACE(c);
    Frame f;
    ASSERT_TRUE(tx.encode(OperatorCmdMsg{}, f));
    ASSERT_EQ(f.len, 8);
    EXPECT_EQ(0, std::memcmp(f.data.data(), want[c], 8)) << hex(f);
    EXPECT_EQ(e2e_p01_crc(0x123, want[c], 8), want[c][0]);
    EXPECT_EQ(ref_p01(0x123, want[c], 8), want[c][0]);
    EXPECT_TRUE(e2e_crc_valid(*dbc.find("OPERATOR_CMD"), f));
    Frame g = f;
    g.data[0] = 0;
    ASSERT_TRUE(e2e_reprotect(dbc, g, static_cast<std::uint16_t>(c)));
    EXPECT_EQ(g.data, f.data);
    Decoded d;
    EXPECT_EQ(rx.decode(f, d), Reject::kNone);
  }
}

// AUTOSAR_PRS_E2EProtocol (R20-11), 6.6.5 E2E Profile 5 Protocol Examples, Table 6.47 (short
// example): DataID 0x1234, Offset 0, 8 bytes, all data 0; counter 0 -> CRC 0xCA1C, counter 1 ->
// 0x8DCF (the counter-1 frame as in the 'e2e' package's test_p05.py, which follows the same table).
TEST(E2eProfiles, P05ReproducesTheAutosarProtocolExample) {
  const std::uint8_t want[2][8] = {{0x1C, 0xCA, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00},   // counter 0
                                   {0xCF, 0x8D, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00}};  // counter 1
  // ENC_BOOM is 8 bytes: Position raw 0, Status 0, SyncCycle 0 leave the data all 0.
  const Dbc dbc = with_message("ENC_BOOM", 8, 0x1234);
  FrameCodec tx(dbc), rx(dbc);
  for (int c = 0; c < 2; ++c) {
    SCOPED_TRACE(c);
    Frame f;
    ASSERT_TRUE(tx.encode(0, EncoderMsg{}, f));
    ASSERT_EQ(f.len, 8);
    EXPECT_EQ(0, std::memcmp(f.data.data(), want[c], 8)) << hex(f);
    const std::uint16_t crc = static_cast<std::uint16_t>(want[c][0] | want[c][1] << 8);
    EXPECT_EQ(e2e_p05_crc(0x1234, want[c], 8), crc);
    EXPECT_EQ(ref_p05(0x1234, want[c], 8), crc);
    EXPECT_TRUE(e2e_crc_valid(*dbc.find("ENC_BOOM"), f));
    Frame g = f;
    g.data[0] = g.data[1] = 0;
    ASSERT_TRUE(e2e_reprotect(dbc, g, static_cast<std::uint16_t>(c)));
    EXPECT_EQ(g.data, f.data);
    Decoded d;
    EXPECT_EQ(rx.decode(f, d), Reject::kNone);
  }
  // The counter byte is covered: the counter-0 frame with counter 1 fails.
  Frame bad;
  bad.id = 0x181;
  bad.len = 8;
  bad.flags = kFrameFd | kFrameBrs;
  std::memcpy(bad.data.data(), want[0], 8);
  bad.data[2] = 1;
  EXPECT_FALSE(e2e_crc_valid(*dbc.find("ENC_BOOM"), bad));
}

// Every message of the map, random payloads: the codec's table-driven CRCs equal the bitwise
// reference, and e2e_reprotect / e2e_crc_valid put and find them where the profile says.
TEST(E2eProfiles, CodecCrcsEqualTheBitwiseReferenceOnEveryMessage) {
  const Dbc& dbc = project_dbc();
  std::mt19937_64 rng(1905);
  for (const MessageDef& m : dbc.messages) {
    SCOPED_TRACE(m.name);
    ASSERT_TRUE(m.e2e_profile == 1 || m.e2e_profile == 5);
    EXPECT_EQ(m.e2e_profile == 5, m.fd);  // P05 exactly on the CAN FD frames
    for (int i = 0; i < 200; ++i) {
      Frame f;
      f.id = m.id;
      f.len = m.size;
      f.flags = m.fd ? (kFrameFd | kFrameBrs) : 0;
      for (std::size_t b = 0; b < m.size; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
      const auto counter = static_cast<std::uint16_t>(rng() % (m.e2e_profile == 1 ? 15 : 256));
      ASSERT_TRUE(e2e_reprotect(dbc, f, counter));
      ASSERT_TRUE(e2e_crc_valid(m, f));
      if (m.e2e_profile == 1) {
        EXPECT_EQ(f.data[1] & 0x0F, counter);
        EXPECT_EQ(f.data[0], ref_p01(m.e2e_data_id, f.data.data(), f.len));
        EXPECT_EQ(f.data[0], e2e_p01_crc(m.e2e_data_id, f.data.data(), f.len));
      } else {
        EXPECT_EQ(f.data[2], counter);
        const std::uint16_t want = ref_p05(m.e2e_data_id, f.data.data(), f.len);
        EXPECT_EQ(f.data[0], want & 0xFF);
        EXPECT_EQ(f.data[1], want >> 8);
        EXPECT_EQ(e2e_p05_crc(m.e2e_data_id, f.data.data(), f.len), want);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Error detection

// One realistic frame of each message, as the codec sends it.
Frame realistic_frame(MessageKind kind, std::uint64_t seed) {
  const Dbc& dbc = project_dbc();
  FrameCodec tx(dbc);
  std::mt19937_64 rng(seed);
  Frame f;
  const smp::Sample s = smp::make_sample(dbc, kind, smp::Pick::kRandom, rng);
  for (std::uint64_t i = 0; i < seed % 7; ++i) EXPECT_TRUE(smp::encode(tx, s, f));  // some counter value
  EXPECT_TRUE(smp::encode(tx, s, f));
  return f;
}

// The syndrome of each single-bit error of a valid P05 frame: the CRC the receiver computes XOR
// the CRC field it reads. The CRC is affine over GF(2), so an error pattern's syndrome is the XOR
// of its bits' syndromes, and the check fails exactly when that is not 0.
std::vector<std::uint16_t> p05_syndromes(const MessageDef& m, const Frame& f) {
  std::vector<std::uint16_t> s(8u * f.len);
  for (unsigned i = 0; i < s.size(); ++i) {
    Frame g = f;
    flip(g, i);
    s[i] = static_cast<std::uint16_t>(e2e_p05_crc(m.e2e_data_id, g.data.data(), g.len) ^ (g.data[0] | g.data[1] << 8));
  }
  return s;
}

struct P05Case {
  MessageKind kind;
  std::uint64_t a4;  // undetected 4-bit patterns: tools/safety/residual_error.py's A_4 for this length
};
// 8, 8, 8, 32, 12, 20, 24, 48, 32, 12 and 64 bytes.
constexpr P05Case kP05Cases[] = {{MessageKind::kEncBoom, 64},        {MessageKind::kEncArm, 64},
                                 {MessageKind::kEncBucket, 64},      {MessageKind::kValveStatus, 5393},
                                 {MessageKind::kValveCmd, 226},      {MessageKind::kCtrlStatus, 1130},
                                 {MessageKind::kCtrlRejects, 2086},  {MessageKind::kJobHeader, 25304},
                                 {MessageKind::kJobPoints, 5393},    {MessageKind::kJobAck, 226},
                                 {MessageKind::kCtrlTelemetry, 83713}};

// Every single, double and triple bit error of each P05 frame of the map fails e2e_crc_valid,
// checked frame by frame (2.76 million triples for each 32-byte frame's 256 bits).
TEST(E2eProfiles, EveryOneTwoAndThreeBitErrorOfEveryP05FrameIsDetected) {
  const Dbc& dbc = project_dbc();
  std::size_t p05_messages = 0;
  for (const MessageDef& m : dbc.messages) p05_messages += m.e2e_profile == 5;
  ASSERT_EQ(p05_messages, std::size(kP05Cases));  // every P05 message of the map is below
  for (const P05Case& c : kP05Cases) {
    const MessageDef& m = *dbc.find(smp::message_name(c.kind));
    SCOPED_TRACE(m.name);
    ASSERT_EQ(m.e2e_profile, 5);
    Frame f = realistic_frame(c.kind, 40 + static_cast<std::uint64_t>(c.kind));
    ASSERT_EQ(f.len, m.size);
    ASSERT_TRUE(e2e_crc_valid(m, f));
    const unsigned n = 8u * f.len;
    std::uint64_t tried = 0, passed = 0;
    for (unsigned i = 0; i < n; ++i) {
      flip(f, i);
      ++tried;
      passed += e2e_crc_valid(m, f);
      for (unsigned j = i + 1; j < n; ++j) {
        flip(f, j);
        ++tried;
        passed += e2e_crc_valid(m, f);
        for (unsigned k = j + 1; k < n; ++k) {
          flip(f, k);
          ++tried;
          passed += e2e_crc_valid(m, f);
          flip(f, k);
        }
        flip(f, j);
      }
      flip(f, i);
    }
    const std::uint64_t nn = n;
    EXPECT_EQ(tried, nn + nn * (nn - 1) / 2 + nn * (nn - 1) * (nn - 2) / 6);
    EXPECT_EQ(passed, 0u) << passed << " of " << tried << " errors of weight 1..3 passed the CRC";
    ASSERT_TRUE(e2e_crc_valid(m, f));  // the frame restored
  }
}

// The same through the syndromes (which the residual-error script uses): no weight 1..3 pattern
// has syndrome 0; the weight-4 ones are counted exactly (pairs of pairs with equal syndromes) and
// agree with the script's MacWilliams count, so the Hamming distance is exactly 4; and a found
// weight-4 pattern really passes e2e_crc_valid, and random heavier patterns pass exactly when
// their syndromes XOR to 0 (the linearity the count rests on).
TEST(E2eProfiles, P05SyndromesGiveHammingDistanceFourAndTheScriptsWeightFourCounts) {
  const Dbc& dbc = project_dbc();
  std::mt19937_64 rng(77);
  for (const P05Case& c : kP05Cases) {
    const MessageDef& m = *dbc.find(smp::message_name(c.kind));
    SCOPED_TRACE(m.name);
    const Frame f = realistic_frame(c.kind, 7 + static_cast<std::uint64_t>(c.kind));
    const std::vector<std::uint16_t> s = p05_syndromes(m, f);
    const unsigned n = static_cast<unsigned>(s.size());
    // Weight 1 and 2: all syndromes non-zero and distinct. Weight 3: no s_i ^ s_j equals an s_k.
    std::vector<int> where(65536, -1);
    for (unsigned i = 0; i < n; ++i) {
      ASSERT_NE(s[i], 0) << "bit " << i;
      ASSERT_EQ(where[s[i]], -1) << "bits " << where[s[i]] << " and " << i;
      where[s[i]] = static_cast<int>(i);
    }
    std::vector<std::uint32_t> pairs(65536, 0);
    std::array<unsigned, 4> found{};
    bool have_four = false;
    for (unsigned i = 0; i < n; ++i)
      for (unsigned j = i + 1; j < n; ++j) {
        const std::uint16_t x = static_cast<std::uint16_t>(s[i] ^ s[j]);
        ASSERT_EQ(where[x], -1) << "bits " << i << ", " << j << ", " << where[x];
        ++pairs[x];
      }
    // A 4-set with XOR 0 splits into two pairs of equal syndrome in exactly 3 ways (pairs of
    // pairs cannot share a bit, the single syndromes being distinct).
    std::uint64_t a4 = 0;
    for (std::uint32_t p : pairs)
      if (p > 1) a4 += std::uint64_t{p} * (p - 1) / 2;
    ASSERT_EQ(a4 % 3, 0u);
    a4 /= 3;
    EXPECT_EQ(a4, c.a4);
    // One weight-4 pattern, explicitly.
    std::vector<std::array<unsigned, 2>> first(65536, {~0u, ~0u});
    for (unsigned i = 0; i < n && !have_four; ++i)
      for (unsigned j = i + 1; j < n && !have_four; ++j) {
        auto& e = first[s[i] ^ s[j]];
        if (e[0] == ~0u) e = {i, j};
        else if (e[0] != i && e[1] != i && e[0] != j && e[1] != j) {
          found = {e[0], e[1], i, j};
          have_four = true;
        }
      }
    ASSERT_TRUE(have_four);
    Frame g = f;
    for (unsigned b : found) flip(g, b);
    EXPECT_TRUE(e2e_crc_valid(m, g)) << "bits " << found[0] << " " << found[1] << " " << found[2] << " " << found[3];
    for (int t = 0; t < 20000; ++t) {
      Frame h = f;
      std::uint16_t syn = 0;
      const int w = 4 + static_cast<int>(rng() % 8);
      std::vector<unsigned> bits;
      while (bits.size() < static_cast<std::size_t>(w)) {
        const unsigned b = static_cast<unsigned>(rng() % n);
        if (std::find(bits.begin(), bits.end(), b) != bits.end()) continue;
        bits.push_back(b);
        flip(h, b);
        syn = static_cast<std::uint16_t>(syn ^ s[b]);
      }
      ASSERT_EQ(e2e_crc_valid(m, h), syn == 0) << t;
    }
  }
}

// Why the CAN FD frames moved off the old scheme: CRC-8 J1850 has Hamming distance 3 on a
// 12-byte VALVE_CMD, and one of its undetected 3-bit errors flips the sign bit of Spool1 (+0.25
// becomes -0.75: the boom driven the other way). P05 catches that same pattern.
TEST(E2eProfiles, TheOldCrc8PassesAThreeBitErrorThatFlipsSpool1sSign) {
  const Dbc& dbc = project_dbc();
  const MessageDef& m = *dbc.find("VALVE_CMD");
  const SignalDef& spool1 = *m.find("Spool1");
  ASSERT_EQ(m.size, 12);
  ASSERT_TRUE(spool1.is_signed);
  const unsigned sign_bit = spool1.start_bit + spool1.length - 1u;
  FrameCodec tx(dbc);
  ValveCmdMsg c;
  c.enable = true;
  c.sync_cycle = 4242;
  c.spool = {0.25, -0.125, 0.5};
  Frame now;
  ASSERT_TRUE(tx.encode(c, now));
  // The same content under the old scheme: counter in the low nibble of byte 1 (here: whatever
  // byte 1 holds), CRC-8 in byte 0.
  Frame old = now;
  old.data[0] = old_crc(m.e2e_data_id, old.data.data(), old.len);
  auto old_ok = [&](const Frame& f) { return f.data[0] == old_crc(m.e2e_data_id, f.data.data(), f.len); };
  ASSERT_TRUE(old_ok(old));
  // Look for the sign bit plus two CRC bits first, then the sign bit, one CRC bit and any other bit.
  std::vector<unsigned> pattern;
  for (int pass = 0; pass < 2 && pattern.empty(); ++pass)
    for (unsigned j = 0; j < 8 && pattern.empty(); ++j)
      for (unsigned k = j + 1; k < (pass == 0 ? 8u : 8u * old.len) && pattern.empty(); ++k) {
        if (k == sign_bit) continue;
        Frame g = old;
        flip(g, sign_bit);
        flip(g, j);
        flip(g, k);
        if (old_ok(g)) pattern = {sign_bit, j, k};
      }
  ASSERT_EQ(pattern.size(), 3u) << "no undetected 3-bit error with Spool1's sign bit under the old CRC-8";
  Frame hit = old;
  for (unsigned b : pattern) flip(hit, b);
  EXPECT_TRUE(old_ok(hit));
  const double before = static_cast<double>(get_raw_signed(old.data.data(), spool1.start_bit, spool1.length)) * spool1.factor;
  const double after = static_cast<double>(get_raw_signed(hit.data.data(), spool1.start_bit, spool1.length)) * spool1.factor;
  EXPECT_NEAR(before, 0.25, 1e-4);
  EXPECT_LT(after, -0.5);
  std::printf("old CRC-8 misses bits %u (Spool1 sign), %u, %u of VALVE_CMD: Spool1 %.4f -> %.4f\n", pattern[0],
              pattern[1], pattern[2], before, after);
  // P05 on the real frame: the same three bits are caught.
  Frame now_hit = now;
  for (unsigned b : pattern) flip(now_hit, b);
  EXPECT_TRUE(e2e_crc_valid(m, now));
  EXPECT_FALSE(e2e_crc_valid(m, now_hit));
  FrameCodec rx(dbc);
  Decoded d;
  EXPECT_EQ(rx.decode(now_hit, d), Reject::kBadCrc);
  // And the old scheme on the 8-byte encoder frames: Hamming distance 3 there too.
  bool three = false;
  Frame e = realistic_frame(MessageKind::kEncBoom, 5);
  const MessageDef& em = *dbc.find("ENC_BOOM");
  e.data[0] = old_crc(em.e2e_data_id, e.data.data(), e.len);
  for (unsigned i = 0; i < 64 && !three; ++i)
    for (unsigned j = i + 1; j < 64 && !three; ++j)
      for (unsigned k = j + 1; k < 64 && !three; ++k) {
        Frame g = e;
        flip(g, i);
        flip(g, j);
        flip(g, k);
        three = g.data[0] == old_crc(em.e2e_data_id, g.data.data(), g.len);
      }
  EXPECT_TRUE(three);
}

}  // namespace
