// The canopen_cia406 profile's safety option: a CiA 406 encoder that also sends its position as
// CANopen Safety SRDO 1 (plant_sim/devices/cia406_device), and the ECU's side of it
// (firmware/devices/cia406_master with Config::srdo from the shipped DBC), on the ideal bus of
// tests/support/cia406_bench.hpp. The signature and valid flag read back at start-up, the SRDO
// checked beside TPDO1, and each bad device with the period or time its failure is found at.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "protocol/canopen_safety.hpp"
#include "protocol/dbc.hpp"
#include "tests/support/cia406_bench.hpp"

namespace {

using exc::test::Bench;
using exc::test::kNode;
using namespace exc::test;  // Cia406Master, Cia406Device, Frame, State, co
using Failure = Cia406Master::Failure;
using ConsumerFailure = exc::devices::SrdoConsumer::Failure;

const exc::protocol::Dbc& shipped() {
  static const exc::protocol::Dbc d = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/devices/cia406_encoders.dbc");
  return d;
}

// The master as the node sets it up for a canopen_cia406_srdo boom: SRDO 1 as the shipped DBC gives it.
Cia406Master::Config srdo_master() {
  Cia406Master::Config mc;
  mc.srdo = co::check_cia406_srdo_dbc(shipped(), "ENC_BOOM", kNode);
  mc.srdo_tolerance_counts = 66;  // the node's for the boom (60 deg/s over 1.5 ms, doubled)
  return mc;
}
Cia406Device::Config srdo_device(Cia406Device::Misbehaviour bad = {}, std::uint16_t refresh_ms = 10) {
  Cia406Device::Config dc{kNode, 50000, bad};
  dc.srdo = true;
  dc.srdo_refresh_ms = refresh_ms;
  return dc;
}

TEST(Cia406Srdo, TheShippedDbcGivesEachEncodersSrdo) {
  const char* joints[] = {"ENC_BOOM", "ENC_ARM", "ENC_BUCKET"};
  for (unsigned j = 0; j < 3; ++j) {
    const auto node = static_cast<std::uint8_t>(0x21 + j);
    const co::Cia406Srdo s = co::check_cia406_srdo_dbc(shipped(), joints[j], node);
    EXPECT_EQ(s.normal_id, 0x141u + 2 * j);
    EXPECT_EQ(s.inverted_id, 0x142u + 2 * j);
    EXPECT_EQ(s.refresh_ms, 10);
  }
  const auto refused = [](exc::protocol::Dbc d, const std::string& what) {
    try {
      co::check_cia406_srdo_dbc(d, "ENC_BOOM", kNode);
      return std::string("taken");
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      return m.find(what) != std::string::npos ? std::string() : m;
    }
  };
  exc::protocol::Dbc d = shipped();
  for (auto& m : d.messages)
    if (m.name == "ENC_BOOM_SRDO_INV") m.id = 0x143;
  EXPECT_EQ(refused(d, "ENC_BOOM_SRDO_INV: identifier 323, the predefined connection set gives 322"), "");
  d = shipped();
  for (auto& m : d.messages)
    if (m.name == "ENC_BOOM_SRDO_INV") m.cycle_time_ms = 20;
  EXPECT_EQ(refused(d, "an SRDO's refresh time is one whole 1..65535 ms for both"), "");
  d = shipped();
  for (auto& m : d.messages)
    if (m.name == "ENC_BOOM_SRDO")
      for (auto& s : m.signals) s.factor *= 2;
  EXPECT_EQ(refused(d, "ENC_BOOM_SRDO.Position: scaled otherwise than ENC_BOOM_TPDO1.Position"), "");
  d = shipped();
  std::erase_if(d.messages, [](const auto& m) { return m.name == "ENC_BOOM_SRDO"; });
  EXPECT_EQ(refused(d, "message ENC_BOOM_SRDO missing"), "");
  EXPECT_THROW(co::check_cia406_srdo_dbc(shipped(), "ENC_BOOM", 65), std::invalid_argument);  // no SRDO ids
}

TEST(Cia406Srdo, BringsTheEncoderUpReadsBackItsSignatureAndChecksEveryPair) {
  Bench b(srdo_device(), srdo_master());
  // As without the option (operational in period 51): the two uploads answer at once here.
  EXPECT_EQ(b.until(State::kOperational), 51);
  // After the 11 downloads, before NMT start: 0x13FE:00 then 0x13FF:01, each an expedited upload.
  std::vector<co::SdoFields> sdo;
  for (const Frame& f : b.wire)
    if (co::SdoFields a; (f.id == co::sdo_rx_id(kNode) || f.id == co::sdo_tx_id(kNode)) && co::read_sdo(f, a))
      sdo.push_back(a);
  ASSERT_EQ(sdo.size(), 2 * (Cia406Master::kStartupSteps.size() + 2));
  const std::size_t u = 2 * Cia406Master::kStartupSteps.size();
  EXPECT_EQ(sdo[u].command, co::kSdoUploadRequest);
  EXPECT_EQ(sdo[u].index, 0x13FE);
  EXPECT_EQ(sdo[u + 1].data, co::kSrdoConfigurationValid);
  EXPECT_EQ(sdo[u + 2].command, co::kSdoUploadRequest);
  EXPECT_EQ(sdo[u + 2].index, 0x13FF);
  EXPECT_EQ(sdo[u + 2].sub, 1);
  // CRC-16/XMODEM (Python's binascii.crc_hqx, from 0) over 01 0A00 00 41010000 42010000 02
  // 01 20000460 02 20000420: direction, refresh 10 ms, SRVT, both COB-IDs, mapped, the entries.
  EXPECT_EQ(sdo[u + 3].data, 0x7E4Cu);
  EXPECT_EQ(b.device.srdo_signature(), 0x7E4C);

  // The encoder operational at 50 ms sends its first pair node id x 0.5 ms later (66.5 ms, the
  // 67 ms tick), then every 10 ms; each pair is checked against the last TPDO1, and the joint moves.
  std::uint32_t got = 0;
  for (std::uint32_t k = 0; k < 1000; ++k) {
    b.counts = (k * 977u) % (1u << 17);
    b.period();
    ASSERT_EQ(b.master.state(), State::kOperational) << "period " << k << ": " << b.describe();
    ASSERT_TRUE(b.master.position(got));
  }
  // Pairs at 67, 77, .. 1047 ms: 99, every one valid, none refused or out of order.
  EXPECT_EQ(b.device.srdo_pairs(), 99u);
  EXPECT_EQ(b.master.srdo().counters().pairs, 99u);
  EXPECT_EQ(b.master.srdo().counters().refused + b.master.srdo().counters().out_of_order, 0u);
  EXPECT_EQ(b.master.counters().srdo_unchecked, 0u);
  std::array<std::uint8_t, 8> v{};
  std::int64_t at_us = 0;
  ASSERT_TRUE(b.master.srdo().value(v, at_us));
  EXPECT_EQ(at_us, 1047000);
}

TEST(Cia406Srdo, AnSrdoThatStopsFailsTheEncoderOneSctAfterTheLastPair) {
  Cia406Device::Misbehaviour bad;
  bad.srdo.stops_us = 500000;
  Bench b(srdo_device(bad), srdo_master());
  ASSERT_EQ(b.until(State::kOperational), 51);
  // The last pair at 497 ms; more than the SCT (25 ms) later is the 523 ms tick.
  EXPECT_EQ(b.until(State::kFailed), 523 - 51);
  EXPECT_EQ(b.master.failure(), Failure::kSrdoFailed);
  EXPECT_EQ(b.master.srdo().failure(), ConsumerFailure::kSctTimeout);
  EXPECT_EQ(b.describe(),
            "node 0x21: failed, SRDO failed (no valid pair within the safeguard cycle time (SCT)) at 0.523000 s");
  std::uint32_t got = 0;
  EXPECT_FALSE(b.master.position(got));  // TPDO1 still comes; the encoder is failed
  EXPECT_EQ(b.device.nmt_state(), co::NmtState::kOperational);
}

TEST(Cia406Srdo, AnInvertedFrameThatIsNotTheComplementFailsAtItsPair) {
  Cia406Device::Misbehaviour bad;
  bad.srdo.flip_from_us = 300000;
  Bench b(srdo_device(bad), srdo_master());
  ASSERT_EQ(b.until(State::kOperational), 51);
  EXPECT_EQ(b.until(State::kFailed), 307 - 51);  // the pair at 307 ms
  EXPECT_EQ(b.master.srdo().failure(), ConsumerFailure::kNotInverted);
  EXPECT_EQ(b.master.srdo().counters().pairs, 24u);  // 67 .. 297 ms
}

TEST(Cia406Srdo, AnSrdoPositionOtherThanTpdo1sFailsTheEncoder) {
  Bench b(srdo_device(), srdo_master());
  ASSERT_EQ(b.until(State::kOperational), 51);
  b.counts = 70000;
  for (int k = 0; k < 30; ++k) b.period();  // 81 ms: the pairs of 67 and 77 ms taken
  ASSERT_EQ(b.master.srdo().counters().pairs, 2u);
  // A second sender's pair, as a stuck or crossed channel would send it: each frame well formed,
  // the inverse right, the position off, the joint still. The tolerance is 66 counts, either way,
  // wrapped.
  const auto forged = [&](Bench& x, std::uint32_t counts) {
    const std::array<std::uint8_t, 4> d{static_cast<std::uint8_t>(counts), static_cast<std::uint8_t>(counts >> 8),
                                        static_cast<std::uint8_t>(counts >> 16), 0};
    x.master.on_frame(co::srdo_normal_frame(co::srdo_normal_id(kNode), d), x.t_us);
    x.master.on_frame(co::srdo_inverted_frame(co::srdo_inverted_id(kNode), d), x.t_us);
  };
  forged(b, 70000 + 66);
  forged(b, 70000 - 66);
  EXPECT_EQ(b.master.state(), State::kOperational) << b.describe();
  EXPECT_EQ(b.master.srdo().counters().pairs, 4u);
  forged(b, 70000 + 67);
  EXPECT_EQ(b.master.failure(), Failure::kSrdoMismatch);
  EXPECT_EQ(b.describe(), "node 0x21: failed, SRDO position disagrees with TPDO1's (SRDO 70067 counts, TPDO1 70000, "
                          "at most 66 apart) at 0.081000 s");

  // With the TPDO1s of two windows lost, the last one is older than the tolerance assumes: a pair
  // is then not compared (counted unchecked); the next TPDO1 makes the comparison hold again.
  Bench s(srdo_device(), srdo_master());
  ASSERT_EQ(s.until(State::kOperational), 51);
  s.counts = 70000;
  for (int k = 0; k < 30; ++k) s.period();  // 81 ms
  s.deliver_tpdo = false;
  s.period();
  forged(s, 71000);  // the TPDO1 of the last window is missing, the one before it is the last taken
  EXPECT_EQ(s.master.failure(), Failure::kSrdoMismatch) << "one lost TPDO1: still compared";
  Bench u(srdo_device(), srdo_master());
  ASSERT_EQ(u.until(State::kOperational), 51);
  u.counts = 70000;
  for (int k = 0; k < 30; ++k) u.period();
  u.deliver_tpdo = false;
  u.period();
  u.period();  // 83 ms: no TPDO1 for two windows (and the input timeout comes with the third)
  forged(u, 71000);
  EXPECT_EQ(u.master.state(), State::kOperational) << u.describe();
  EXPECT_EQ(u.master.counters().srdo_unchecked, 1u);
  u.deliver_tpdo = true;
  u.period();  // 84 ms: a TPDO1 again
  forged(u, 71000);
  EXPECT_EQ(u.master.failure(), Failure::kSrdoMismatch);

  Bench w(srdo_device(), srdo_master());  // across the wrap: count 5 and count 2^17 - 5 are 10 apart
  ASSERT_EQ(w.until(State::kOperational), 51);
  w.counts = 5;
  for (int k = 0; k < 30; ++k) w.period();
  forged(w, (1u << 17) - 5);
  EXPECT_EQ(w.master.state(), State::kOperational) << w.describe();
}

TEST(Cia406Srdo, AConfigurationNeverValidatedFailsTheBringUp) {
  Cia406Device::Misbehaviour bad;
  bad.srdo_not_valid = true;
  Bench b(srdo_device(bad), srdo_master());
  EXPECT_EQ(b.until(State::kFailed), 50);
  EXPECT_EQ(b.master.failure(), Failure::kSrdoNotValid);
  EXPECT_EQ(b.master.failed_step(), Cia406Master::kStartupSteps.size());
  EXPECT_EQ(b.describe(), "node 0x21: failed, SRDO configuration not valid reading 0x13FE:00 = 0x0, expected 0xA5 "
                          "at 0.050000 s");
  for (int k = 0; k < 100; ++k) b.period();
  EXPECT_EQ(b.device.nmt_state(), co::NmtState::kPreOperational);  // never started
  EXPECT_EQ(b.device.srdo_pairs(), 0u);
}

TEST(Cia406Srdo, AnEncoderConfiguredForAnotherSrdoFailsOnItsSignature) {
  // Its safety tool set a 20 ms refresh time; the DBC (and so the ECU) says 10 ms.
  Bench b(srdo_device({}, 20), srdo_master());
  EXPECT_EQ(b.until(State::kFailed), 50);
  EXPECT_EQ(b.master.failure(), Failure::kSrdoSignature);
  const std::string d = b.describe();
  char want[160];
  std::snprintf(want, sizeof want, "reading 0x13FF:01 = 0x%X, expected 0x7E4C", b.device.srdo_signature());
  EXPECT_NE(b.device.srdo_signature(), 0x7E4C);
  EXPECT_NE(d.find(want), std::string::npos) << d;
}

TEST(Cia406Srdo, AnEncoderWithoutTheOptionAbortsTheUpload) {
  Bench b(Cia406Device::Config{kNode, 50000, {}}, srdo_master());
  EXPECT_EQ(b.until(State::kFailed), 50);
  EXPECT_EQ(b.master.failure(), Failure::kSdoAbort);
  const std::string d = b.describe();
  EXPECT_EQ(d, "node 0x21: failed, SDO transfer aborted 0x06020000 (object does not exist in the object dictionary) "
               "reading 0x13FE:00 at 0.050000 s");
}

TEST(Cia406Srdo, TheSafetyConfigurationIsReadOnlyToTheEcu) {
  Cia406Device d(srdo_device());
  d.power_on(0);
  d.tick(50000);
  Frame f;
  ASSERT_TRUE(d.next_frame(f));  // boot-up
  const auto answer = [&](const co::SdoEntry& e) { return exc::test::sdo_download(d, e, 50000); };
  EXPECT_EQ(answer({0x1301, 2, 2, 20}), co::abort_code::kReadOnly);
  EXPECT_EQ(answer({0x13FE, 0, 1, 0xA5}), co::abort_code::kReadOnly);
  EXPECT_EQ(answer({0x13FF, 1, 2, 0x7E4C}), co::abort_code::kReadOnly);
  EXPECT_EQ(answer({0x1390, 0, 1, 0}), co::abort_code::kNoObject);
  const auto read = [&](std::uint16_t index, std::uint8_t sub) { return exc::test::sdo_upload(d, index, sub, 50000).data; };
  EXPECT_EQ(read(0x1301, 5), 0x141u);
  EXPECT_EQ(read(0x1301, 6), 0x142u);
  EXPECT_EQ(read(0x1301, 4), 254u);
  EXPECT_EQ(read(0x1381, 2), 0x20040020u);
  EXPECT_EQ(read(0x1381, 3), co::abort_code::kNoSubIndex);
}

}  // namespace
