// CANopen Safety SRDOs (the canopen_cia406 profile's safety option, docs/devices.md): the
// identifiers and the configuration signature against their definitions, then the ECU's consumer
// against the plant's producer on an ideal bus (0.1 ms steps): valid pairs, and each way the
// safety checks fail, at the exact time.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "firmware/devices/srdo_consumer.hpp"
#include "plant_sim/devices/srdo_producer.hpp"
#include "protocol/candump_log.hpp"
#include "tests/support/exchange_log.hpp"
#include "protocol/canopen_safety.hpp"
#include "protocol/dbc.hpp"
#include "protocol/dbc_signals.hpp"

namespace {

namespace co = exc::protocol::canopen;
using exc::devices::SrdoConsumer;
using exc::plant::SrdoProducer;
using exc::protocol::Frame;
using Failure = SrdoConsumer::Failure;
using State = SrdoConsumer::State;

constexpr std::uint8_t kNode = 0x21;
constexpr std::int64_t kStepUs = 100;

// CRC-16-CCITT as its definition gives it: the message times x^16, divided by the polynomial
// x^16 + x^12 + x^5 + 1, one bit at a time from a 17-bit register (independent of the table-free
// loop under test, which folds the byte in first).
std::uint16_t crc_by_division(const std::vector<std::uint8_t>& bytes, std::uint16_t init) {
  std::vector<int> bits;
  for (std::uint8_t b : bytes)
    for (int k = 7; k >= 0; --k) bits.push_back((b >> k) & 1);
  for (int k = 0; k < 16; ++k) bits.push_back(0);
  // The initial value acts as if XORed into the first 16 message bits.
  for (int k = 0; k < 16 && k < static_cast<int>(bits.size()); ++k) bits[static_cast<std::size_t>(k)] ^= (init >> (15 - k)) & 1;
  std::uint32_t reg = 0;
  for (int bit : bits) {
    reg = (reg << 1) | static_cast<std::uint32_t>(bit);
    if (reg & 0x10000u) reg ^= 0x11021u;
  }
  return static_cast<std::uint16_t>(reg);
}

TEST(Srdo, IdentifiersAreTheDefaultsOfEachNode) {
  EXPECT_EQ(co::srdo_normal_id(1), 0x101u);
  EXPECT_EQ(co::srdo_inverted_id(1), 0x102u);
  EXPECT_EQ(co::srdo_normal_id(kNode), 0x141u);
  EXPECT_EQ(co::srdo_inverted_id(kNode), 0x142u);
  EXPECT_EQ(co::srdo_normal_id(64), 0x17Fu);
  EXPECT_EQ(co::srdo_inverted_id(64), 0x180u);
  EXPECT_TRUE(co::valid_srdo_node_id(64));
  EXPECT_FALSE(co::valid_srdo_node_id(65));  // beyond 0x180: no SRDO identifier left
}

TEST(Srdo, TheSignatureIsCrc16CcittOverTheParametersInOrder) {
  // The CRC catalogue's check value of CRC-16/XMODEM (this CRC from 0) for "123456789".
  const std::string check = "123456789";
  const std::vector<std::uint8_t> digits(check.begin(), check.end());
  EXPECT_EQ(co::crc16_ccitt(digits, 0), 0x31C3);
  EXPECT_EQ(crc_by_division(digits, 0), 0x31C3);
  EXPECT_EQ(co::crc16_ccitt(digits, 0xFFFF), crc_by_division(digits, 0xFFFF));

  co::SrdoConfig c;
  c.direction = co::SrdoDirection::kTransmit;
  c.sct_ms = 10;
  c.srvt_ms = 0;
  c.cob_normal = co::srdo_normal_id(kNode);
  c.cob_inverted = co::srdo_inverted_id(kNode);
  c.mapped = 2;
  c.mapping[0] = 0x60040020;  // the position value
  c.mapping[1] = 0x62040020;  // its inverted copy (a manufacturer's object)
  // The bytes in the order the signature takes them, little-endian, written out by hand.
  const std::vector<std::uint8_t> bytes{0x01, 0x0A, 0x00, 0x00, 0x41, 0x01, 0x00, 0x00, 0x42, 0x01, 0x00, 0x00,
                                        0x02, 0x01, 0x20, 0x00, 0x04, 0x60, 0x02, 0x20, 0x00, 0x04, 0x62};
  EXPECT_EQ(co::srdo_signature(c), crc_by_division(bytes, 0));
  co::SrdoConfig other = c;
  other.sct_ms = 11;
  EXPECT_NE(co::srdo_signature(other), co::srdo_signature(c));
}

TEST(Srdo, TheInvertedFrameIsEachBytesComplement) {
  const std::array<std::uint8_t, 4> d{0x12, 0x34, 0x00, 0xFF};
  const Frame n = co::srdo_normal_frame(0x141, d), i = co::srdo_inverted_frame(0x142, d);
  EXPECT_EQ(n.len, 4);
  EXPECT_EQ(i.data[0], 0xED);
  EXPECT_EQ(i.data[3], 0x00);
  EXPECT_TRUE(co::srdo_is_inverse(n, i));
  Frame flipped = i;
  flipped.data[2] ^= 0x80;
  EXPECT_FALSE(co::srdo_is_inverse(n, flipped));
  Frame shorter = i;
  shorter.len = 3;
  EXPECT_FALSE(co::srdo_is_inverse(n, shorter));
}

// The producer (refresh 10 ms) and the consumer (SCT 25 ms, SRVT 5 ms), both started at 0.
struct Bench {
  explicit Bench(SrdoProducer::Misbehaviour bad = {})
      : producer({kNode, co::srdo_normal_id(kNode), co::srdo_inverted_id(kNode), 4, 10000, bad}),
        consumer({co::srdo_normal_id(kNode), co::srdo_inverted_id(kNode), 4, 25000, 5000}) {
    producer.start(0);
    consumer.start(0);
  }
  SrdoProducer producer;
  SrdoConsumer consumer;
  std::int64_t t_us = 0;
  std::uint32_t counts = 0;
  std::vector<Frame> wire;

  void step() {
    t_us += kStepUs;
    const std::array<std::uint8_t, 4> d{static_cast<std::uint8_t>(counts), static_cast<std::uint8_t>(counts >> 8),
                                        static_cast<std::uint8_t>(counts >> 16), static_cast<std::uint8_t>(counts >> 24)};
    producer.set_data(d);
    producer.tick(t_us);
    for (Frame f; producer.next_frame(f);) {
      wire.push_back(f);
      consumer.on_frame(f, t_us);
    }
    consumer.tick(t_us);
  }
  // Steps until the consumer fails (or `limit_us`): the time it failed, -1 if it did not.
  std::int64_t until_failed(std::int64_t limit_us) {
    while (t_us < limit_us) {
      step();
      if (consumer.state() == State::kFailed) return consumer.failed_at_us();
    }
    return -1;
  }
};

TEST(Srdo, PairsEveryRefreshTimeAreTakenWithTheirData) {
  Bench b;
  for (int k = 0; k < 10000; ++k) {  // 1 s
    b.counts = 70000 + static_cast<std::uint32_t>(k);
    b.step();
  }
  EXPECT_EQ(b.consumer.state(), State::kRunning);
  // The first pair at node id x 0.5 ms = 16.5 ms, then one every 10 ms: 99 by 1 s.
  EXPECT_EQ(b.producer.pairs(), 99u);
  EXPECT_EQ(b.consumer.counters().pairs, 99u);
  EXPECT_EQ(b.consumer.counters().refused + b.consumer.counters().out_of_order, 0u);
  ASSERT_EQ(b.wire.size(), 198u);
  EXPECT_EQ(b.wire[0].id, 0x141u);
  EXPECT_EQ(b.wire[1].id, 0x142u);
  std::array<std::uint8_t, 4> v{};
  std::int64_t at = 0;
  ASSERT_TRUE(b.consumer.value(v, at));
  EXPECT_EQ(at, 996500);  // the last pair: 16.5 ms + 98 x 10 ms
  EXPECT_EQ(v[0] | v[1] << 8 | v[2] << 16, 70000 + 9964);
}

TEST(Srdo, APairThatStopsFailsOneSctAfterTheLastValidOne) {
  SrdoProducer::Misbehaviour stops;
  stops.stops_us = 500000;  // the last pair at 496.5 ms
  Bench b(stops);
  EXPECT_EQ(b.until_failed(2000000), 496500 + 25000 + kStepUs);  // the first step past the SCT
  EXPECT_EQ(b.consumer.failure(), Failure::kSctTimeout);
  std::array<std::uint8_t, 4> v{};
  std::int64_t at = 0;
  EXPECT_FALSE(b.consumer.value(v, at)) << "a failed SRDO gives no value";
}

TEST(Srdo, AnInvertedFrameLaterThanTheSrvtFails) {
  SrdoProducer::Misbehaviour late;
  late.inverted_delay_us = 5100;
  Bench b(late);
  EXPECT_EQ(b.until_failed(100000), 16500 + 5000 + kStepUs);  // the normal at 16.5 ms, the SRVT 5 ms
  EXPECT_EQ(b.consumer.failure(), Failure::kSrvtTimeout);
  EXPECT_EQ(b.consumer.counters().pairs, 0u);
  SrdoProducer::Misbehaviour in_time;
  in_time.inverted_delay_us = 5000;  // at the SRVT: in time
  Bench ok(in_time);
  EXPECT_EQ(ok.until_failed(1000000), -1);
  EXPECT_EQ(ok.consumer.counters().pairs, 98u);  // the 99th inverted frame is due after 1 s
}

TEST(Srdo, AnInvertedFrameThatIsNotTheComplementFailsAtOnce) {
  SrdoProducer::Misbehaviour flips;
  flips.flip_from_us = 300000;  // the pair at 306.5 ms
  Bench b(flips);
  EXPECT_EQ(b.until_failed(1000000), 306500);
  EXPECT_EQ(b.consumer.failure(), Failure::kNotInverted);
  EXPECT_EQ(b.consumer.counters().pairs, 29u);
}

TEST(Srdo, AProducerThatNeverStartsFailsOneSctAfterTheStart) {
  Bench b;
  b.producer.stop();
  EXPECT_EQ(b.until_failed(100000), 25000 + kStepUs);
  EXPECT_EQ(b.consumer.failure(), Failure::kSctTimeout);
}

TEST(Srdo, FramesOfAWrongFormOrOrderAreNotActedOn) {
  Bench b;
  const std::array<std::uint8_t, 4> d{1, 2, 3, 4};
  Frame fd = co::srdo_normal_frame(0x141, d);
  fd.flags = exc::protocol::kFrameFd;
  b.consumer.on_frame(fd, 100);
  Frame ext = co::srdo_normal_frame(0x141, d);
  ext.flags = exc::protocol::kFrameExtended;
  b.consumer.on_frame(ext, 100);
  EXPECT_EQ(b.consumer.counters().refused, 2u);
  b.consumer.on_frame(co::srdo_inverted_frame(0x142, d), 100);  // no pair open
  b.consumer.on_frame(co::srdo_normal_frame(0x141, d), 200);
  const std::array<std::uint8_t, 4> other{9, 9, 9, 9};
  b.consumer.on_frame(co::srdo_normal_frame(0x141, other), 300);  // a second normal frame: ignored
  EXPECT_EQ(b.consumer.counters().out_of_order, 2u);
  b.consumer.on_frame(co::srdo_inverted_frame(0x142, d), 400);  // the first normal's complement
  std::array<std::uint8_t, 4> v{};
  std::int64_t at = 0;
  ASSERT_TRUE(b.consumer.value(v, at));
  EXPECT_EQ(v, d);
  EXPECT_EQ(at, 400);
  EXPECT_EQ(b.consumer.state(), State::kRunning);
  // A frame of another length than the mapping's: the mapping is not the configured one.
  b.consumer.on_frame(co::srdo_normal_frame(0x141, std::array<std::uint8_t, 3>{1, 2, 3}), 500);
  EXPECT_EQ(b.consumer.failure(), Failure::kWrongLength);
  // Failed stays failed: a valid pair now is not taken, until started again.
  b.consumer.on_frame(co::srdo_normal_frame(0x141, d), 600);
  b.consumer.on_frame(co::srdo_inverted_frame(0x142, d), 700);
  EXPECT_EQ(b.consumer.counters().pairs, 1u);
  b.consumer.start(800);
  b.consumer.on_frame(co::srdo_normal_frame(0x141, d), 900);
  b.consumer.on_frame(co::srdo_inverted_frame(0x142, d), 1000);
  EXPECT_EQ(b.consumer.counters().pairs, 2u);
  EXPECT_EQ(b.consumer.state(), State::kRunning);
}

// The boom encoder's pairs for 1 s as the shipped DBC decodes them (our generic decoder); the
// same log is written for canmatrix (tests/devices/check_device_log.py srdo) when asked.
TEST(Srdo, TheExchangeDecodesWithTheShippedDbc) {
  Bench b;
  b.counts = 65536 + 1234;
  while (b.t_us < 1000000) b.step();
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/devices/cia406_encoders.dbc");
  ASSERT_EQ(b.wire.size(), 2 * b.producer.pairs());
  for (std::size_t i = 0; i < b.wire.size(); ++i) {
    const Frame& f = b.wire[i];
    const exc::protocol::MessageDef* m = dbc.find_id(f.id);
    ASSERT_NE(m, nullptr) << "frame 0x" << std::hex << f.id << " is not in the DBC";
    EXPECT_EQ(m->name, i % 2 == 0 ? "ENC_BOOM_SRDO" : "ENC_BOOM_SRDO_INV");
    ASSERT_EQ(f.len, m->size);
    const auto sig = exc::protocol::decode_message(*m, std::span<const std::uint8_t>(f.data.data(), f.len));
    ASSERT_EQ(sig.size(), 1u);
    if (i % 2 == 0)
      EXPECT_NEAR(sig[0].value, (65536 + 1234) * 2 * M_PI / 131072 - M_PI, 1e-12);
    else
      EXPECT_EQ(sig[0].value, static_cast<double>(~std::uint32_t{65536 + 1234}));
  }
  EXPECT_TRUE(exc::test::write_exchange_log("EXC_SRDO_LOG", b.wire));
}

}  // namespace
