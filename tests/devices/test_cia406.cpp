// The canopen_cia406 profile: the ECU's side (firmware/devices/cia406_master) against the plant's
// encoder (plant_sim/devices/cia406_device) on an ideal bus, 1 ms periods; the bad devices of
// docs/devices.md, each with the period its failure is found in; the shipped DBC's check.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "firmware/devices/cia406_master.hpp"
#include "firmware/devices/text_out.hpp"
#include "plant_sim/devices/cia406_device.hpp"
#include "protocol/candump_log.hpp"
#include "tests/support/cia406_bench.hpp"
#include "tests/support/exchange_log.hpp"
#include "protocol/canopen.hpp"
#include "protocol/frame_maps.hpp"
#include "protocol/dbc.hpp"
#include "protocol/dbc_signals.hpp"

namespace {

namespace co = exc::protocol::canopen;
using exc::devices::Cia406Master;
using exc::plant::Cia406Device;
using exc::protocol::Frame;
using State = Cia406Master::State;
using Failure = Cia406Master::Failure;

using exc::test::Bench;
using exc::test::kNode;

TEST(Cia406, BringsTheEncoderUpAndReadsItEveryPeriod) {
  Bench b;
  // Boot-up at 50 ms; the 11 downloads and NMT start answer at once on this bus; operational at
  // the encoder's first heartbeat, its next period.
  EXPECT_EQ(b.until(State::kOperational), 51);
  EXPECT_EQ(b.device.nmt_state(), co::NmtState::kOperational);
  EXPECT_EQ(b.device.counts_per_rev(), 1u << 17);
  EXPECT_EQ(b.device.sync_window_us(), 500u);
  EXPECT_EQ(b.device.heartbeat_ms(), 10);
  EXPECT_TRUE(b.device.tpdo_valid());
  // The exchange in order: reset, boot-up, each download and its answer, start, heartbeat.
  ASSERT_GE(b.wire.size(), 2 + 2 * Cia406Master::kStartupSteps.size() + 2);
  std::vector<Frame> w;
  for (const Frame& f : b.wire)
    if (f.id != co::kSyncId) w.push_back(f);
  EXPECT_EQ(w[0].id, co::kNmtId);
  EXPECT_EQ(w[0].data[0], 0x82);
  EXPECT_EQ(w[1].id, co::heartbeat_id(kNode));
  EXPECT_EQ(w[1].data[0], 0x00);
  for (std::size_t k = 0; k < Cia406Master::kStartupSteps.size(); ++k) {
    co::SdoFields q, a;
    ASSERT_TRUE(co::read_sdo(w[2 + 2 * k], q));
    ASSERT_TRUE(co::read_sdo(w[3 + 2 * k], a));
    EXPECT_EQ(q.index, Cia406Master::kStartupSteps[k].index);
    EXPECT_EQ(a.command, co::kSdoDownloadDone) << "step " << k;
  }
  const std::size_t after = 2 + 2 * Cia406Master::kStartupSteps.size();
  EXPECT_EQ(w[after].id, co::kNmtId);
  EXPECT_EQ(w[after].data[0], 0x01);
  EXPECT_EQ(w[after].data[1], kNode);

  // Operational: each period's position is this SYNC's.
  std::uint32_t got = 0;
  const std::uint64_t before = b.master.counters().positions;  // the period it became operational
  for (std::uint32_t k = 0; k < 1000; ++k) {
    b.counts = (k * 977u) % (1u << 17);
    b.period();
    ASSERT_TRUE(b.master.position(got)) << "period " << k << ": " << b.describe();
    ASSERT_EQ(got, b.counts);
  }
  EXPECT_EQ(b.master.counters().positions - before, 1000u);
  EXPECT_GE(b.master.counters().heartbeats, 100u);
  EXPECT_EQ(b.master.counters().late + b.master.counters().refused + b.master.counters().doubled, 0u);
}

TEST(Cia406, AnEncoderThatNeverBootsFailsAtTheBootTimeout) {
  Cia406Device::Misbehaviour bad;
  bad.silent = true;
  Bench b(bad);
  EXPECT_EQ(b.until(State::kFailed), 1000);  // boot_timeout_us
  EXPECT_EQ(b.master.failure(), Failure::kNoBootUp);
}

TEST(Cia406, AnSdoAbortAtStartUpFailsAtOnceAndSaysWhat) {
  Cia406Device::Misbehaviour bad;
  bad.abort_index = 0x6001;
  Bench b(bad);
  EXPECT_EQ(b.until(State::kFailed), 50);
  EXPECT_EQ(b.master.failure(), Failure::kSdoAbort);
  EXPECT_EQ(b.master.abort_code(), co::abort_code::kValueRange);
  EXPECT_EQ(b.master.failed_step(), 1u);
  const std::string d = b.describe();
  EXPECT_NE(d.find("0x06090030 (invalid value for parameter) writing 0x6001:00 = 131072"), std::string::npos) << d;
  std::uint32_t got = 0;
  for (int k = 0; k < 100; ++k) b.period();
  EXPECT_FALSE(b.master.position(got));
  EXPECT_NE(b.device.nmt_state(), co::NmtState::kOperational);  // never started
}

TEST(Cia406, AnEncoderThatStaysPreOperationalFailsAtTheStartTimeout) {
  Cia406Device::Misbehaviour bad;
  bad.stay_pre_operational = true;
  Bench b(bad);
  EXPECT_EQ(b.until(State::kFailed), 50 + 200);
  EXPECT_EQ(b.master.failure(), Failure::kStayedPreOperational);
}

TEST(Cia406, AMissingHeartbeatFailsOneTimeoutAfterTheLastOne) {
  Cia406Device::Misbehaviour bad;
  bad.heartbeat_stops_us = 500000;
  Bench b(bad);
  ASSERT_EQ(b.until(State::kOperational), 51);
  // Heartbeats at 51 ms, then every 10 ms from 60: the last at 490 ms; failed once more than
  // 25 ms have passed.
  EXPECT_EQ(b.until(State::kFailed), 516 - 51);
  EXPECT_EQ(b.master.failure(), Failure::kHeartbeatLost);
  std::uint32_t got = 0;
  EXPECT_FALSE(b.master.position(got));
}

TEST(Cia406, AWrongPdoLengthFailsAtTheFirstOne) {
  Cia406Device::Misbehaviour bad;
  bad.pdo_length = 6;
  Bench b(bad);
  EXPECT_EQ(b.until(State::kFailed), 51);  // operational at 51, and that period's SYNC brings the first TPDO1
  EXPECT_EQ(b.master.failure(), Failure::kBadPdoLength);
  EXPECT_EQ(b.master.counters().refused, 1u);
  EXPECT_EQ(b.master.counters().positions, 0u);
}

TEST(Cia406, ARestartedEncoderFails) {
  Cia406Device::Misbehaviour bad;
  bad.restart_us = 300000;
  Bench b(bad, {}, 10000);  // boots in 10 ms: its boot-up comes before the heartbeat timeout
  EXPECT_EQ(b.until(State::kFailed), 310);
  EXPECT_EQ(b.master.failure(), Failure::kRestarted);
}

TEST(Cia406, OurSixByteSyncIsAnEmergencyForACanopenDevice) {
  Bench b;
  ASSERT_EQ(b.until(State::kOperational), 51);
  b.sync_bytes = 6;
  b.period();
  EXPECT_EQ(b.master.state(), State::kFailed);
  EXPECT_EQ(b.master.failure(), Failure::kEmergency);
  EXPECT_EQ(b.master.emergency_code(), 0x8240);  // CiA 301: unexpected SYNC data length
  EXPECT_EQ(b.device.emcy_sent(), 1u);
  EXPECT_NE(b.describe().find("error code 0x8240: unexpected SYNC data length"), std::string::npos) << b.describe();
}

// An encoder left at 0x1019 = 0 (every device's default) takes a SYNC with a counter for no SYNC
// at all, as CiA 301 stacks do: no TPDO1, one EMCY however many come.
TEST(Cia406, ASyncWithACounterIsNoSyncForAnEncoderAtTheDefault) {
  Bench b;
  ASSERT_EQ(b.until(State::kOperational), 51);
  const std::uint64_t positions = b.master.counters().positions;
  b.sync_bytes = 1;
  for (int k = 0; k < 3; ++k) b.period();
  EXPECT_EQ(b.master.failure(), Failure::kEmergency);
  EXPECT_EQ(b.master.emergency_code(), 0x8240);
  EXPECT_EQ(b.master.counters().positions, positions);
  EXPECT_EQ(b.device.sync_length_errors(), 3u);
  EXPECT_EQ(b.device.emcy_sent(), 1u);
}

// A bought encoder an earlier user saved for a counting SYNC (0x1019 = 240) answers our SYNC, from
// its boot-up on, with the emergency: the bring-up fails in that period and names it.
TEST(Cia406, AnEncoderSavedForACountingSyncFailsTheBringUpAndSaysWhy) {
  Cia406Device::Misbehaviour bad;
  bad.saved_sync_overflow = 240;
  Bench b(bad);
  EXPECT_EQ(b.until(State::kFailed), 50);
  EXPECT_EQ(b.master.failure(), Failure::kEmergency);
  EXPECT_EQ(b.master.counters().positions, 0u);
  EXPECT_NE(b.describe().find("unexpected SYNC data length"), std::string::npos) << b.describe();
}

// Written to 2..240, the encoder wants the counter: then a SYNC without one is the wrong length.
TEST(Cia406, TheDeviceTakesTheSyncLengthItsCounterOverflowGives) {
  Cia406Device d({kNode, 0, {}});
  d.power_on(0);
  d.tick(0);
  Frame f;
  ASSERT_TRUE(d.next_frame(f));  // boot-up
  d.on_frame(co::nmt_frame(co::NmtCommand::kStart, kNode), 0);
  d.on_frame(co::sdo_download_frame(kNode, {0x1019, 0, 1, 240}), 0);
  ASSERT_TRUE(d.next_frame(f));
  ASSERT_EQ(f.data[0], co::kSdoDownloadDone);
  d.on_frame(co::sync_frame(7), 0);
  ASSERT_TRUE(d.next_frame(f));
  EXPECT_EQ(f.id, co::tpdo1_id(kNode));
  d.on_frame(co::sync_frame(), 0);
  ASSERT_TRUE(d.next_frame(f));
  EXPECT_EQ(f.id, co::emcy_id(kNode));
  EXPECT_EQ(f.data[0] | f.data[1] << 8, co::kEmcySyncLength);
  EXPECT_EQ(d.sync_length_errors(), 1u);
}

TEST(Cia406, ALateOrDoubledTpdoIsNotThisSyncsPosition) {
  Bench b;
  ASSERT_EQ(b.until(State::kOperational), 51);
  std::uint32_t got = 0;
  b.tpdo_delay_us = 501;  // beyond the 500 us window
  b.period();
  EXPECT_FALSE(b.master.position(got));
  EXPECT_EQ(b.master.counters().late, 1u);
  b.tpdo_delay_us = 500;  // at its edge: in time
  b.period();
  EXPECT_TRUE(b.master.position(got));
  b.tpdo_delay_us = 0;
  b.period();
  ASSERT_TRUE(b.master.position(got));
  Frame copy = co::sdo_answer_frame(kNode, 0, 0, 0, 0);  // any frame: then a second TPDO1
  copy.id = co::tpdo1_id(kNode);
  copy.len = 4;
  b.master.on_frame(copy, b.t_us);
  EXPECT_FALSE(b.master.position(got));
  EXPECT_EQ(b.master.counters().doubled, 1u);
  b.deliver_tpdo = false;  // none at all: no position, and no failure (the node's input checks decide)
  b.period();
  EXPECT_FALSE(b.master.position(got));
  EXPECT_EQ(b.master.state(), State::kOperational);
}

TEST(Cia406, FramesOfAWrongFormAreRefusedNotActedOn) {
  Bench b;
  ASSERT_EQ(b.until(State::kOperational), 51);
  b.deliver_tpdo = false;  // this period's TPDO1 comes from the test: one count beyond the range
  b.period();
  Frame beyond = co::sdo_answer_frame(kNode, 0, 0, 0, 0);
  beyond.id = co::tpdo1_id(kNode);
  beyond.len = 4;
  beyond.data = {0x00, 0x00, 0x02, 0x00};  // 2^17
  b.master.on_frame(beyond, b.t_us);
  std::uint32_t got = 0;
  EXPECT_FALSE(b.master.position(got));
  EXPECT_EQ(b.master.counters().refused, 1u);
  beyond.data = {0xFF, 0xFF, 0x01, 0x00};  // 2^17 - 1: the last count
  b.master.on_frame(beyond, b.t_us);
  ASSERT_TRUE(b.master.position(got));
  EXPECT_EQ(got, (1u << 17) - 1);
  b.deliver_tpdo = true;
  Frame hb = co::heartbeat_frame(kNode, co::NmtState::kStopped);
  hb.len = 2;  // not a heartbeat
  b.master.on_frame(hb, b.t_us);
  Frame fd = co::heartbeat_frame(kNode, co::NmtState::kStopped);
  fd.flags = exc::protocol::kFrameFd;
  b.master.on_frame(fd, b.t_us);
  EXPECT_EQ(b.master.state(), State::kOperational);
  EXPECT_EQ(b.master.counters().refused, 3u);
  b.master.on_frame(co::heartbeat_frame(kNode, co::NmtState::kStopped), b.t_us);  // a real one
  EXPECT_EQ(b.master.failure(), Failure::kLeftOperational);
  char buf[160];
  b.master.describe(buf);
  EXPECT_NE(std::string(buf).find("heartbeat says stopped"), std::string::npos) << buf;
}

TEST(Cia406, TheDeviceRefusesWhatItsDictionaryDoesNot) {
  Cia406Device d({kNode, 0, {}});
  d.power_on(0);
  d.tick(0);
  Frame f;
  ASSERT_TRUE(d.next_frame(f));  // boot-up
  const auto answer = [&](const co::SdoEntry& e) { return exc::test::sdo_download(d, e, 0); };
  EXPECT_EQ(answer({0x6004, 0, 4, 1}), co::abort_code::kReadOnly);
  EXPECT_EQ(answer({0x2000, 0, 4, 1}), co::abort_code::kNoObject);
  EXPECT_EQ(answer({0x6001, 1, 4, 1}), co::abort_code::kNoSubIndex);
  EXPECT_EQ(answer({0x6001, 0, 2, 1}), co::abort_code::kLengthMismatch);
  EXPECT_EQ(answer({0x1A00, 1, 4, 0x60040020}), co::abort_code::kDeviceState);  // TPDO1 still valid
  EXPECT_EQ(answer({0x1800, 1, 4, 0x80000000u | co::tpdo1_id(kNode)}), 0u);
  EXPECT_EQ(answer({0x1A00, 1, 4, 0x60040020}), co::abort_code::kDeviceState);  // count not 0
  EXPECT_EQ(answer({0x1A00, 0, 1, 0}), 0u);
  EXPECT_EQ(answer({0x1A00, 1, 4, 0x60030020}), co::abort_code::kNotMappable);
  EXPECT_EQ(answer({0x6001, 0, 4, 0}), co::abort_code::kValueRange);
  EXPECT_EQ(answer({0x1019, 0, 1, 1}), co::abort_code::kValueRange);    // reserved
  EXPECT_EQ(answer({0x1019, 0, 1, 241}), co::abort_code::kValueRange);  // reserved
  EXPECT_EQ(answer({0x1019, 0, 4, 0}), co::abort_code::kLengthMismatch);
}

const exc::protocol::Dbc& shipped() {
  static const exc::protocol::Dbc d = exc::protocol::load_dbc(EXC_SOURCE_DIR "/config/devices/cia406_encoders.dbc");
  return d;
}

TEST(Cia406, TheShippedDbcIsThePredefinedConnectionSet) {
  const std::string joints[] = {"ENC_BOOM", "ENC_ARM", "ENC_BUCKET"};
  for (unsigned j = 0; j < 3; ++j) {
    const co::Cia406Encoder e = co::check_cia406_dbc(shipped(), joints[j]);
    EXPECT_EQ(e.node_id, 0x21 + j);
    EXPECT_EQ(e.counts_per_rev, 1u << 17);
    EXPECT_DOUBLE_EQ(e.offset_rad, -M_PI);
  }
  exc::protocol::Dbc bad = shipped();
  for (auto& m : bad.messages)
    if (m.name == "ENC_ARM_HEARTBEAT") m.id = 0x723;
  try {
    co::check_cia406_dbc(bad, "ENC_ARM");
    FAIL() << "a heartbeat of another node was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ENC_ARM_HEARTBEAT: identifier 1827, the predefined connection set gives 1826"),
              std::string::npos)
        << e.what();
  }
  bad = shipped();
  for (auto& m : bad.messages)
    if (m.name == "SYNC") m.size = 1;
  try {
    co::check_cia406_dbc(bad, "ENC_ARM");
    FAIL() << "a SYNC with a counter was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SYNC: 1 bytes; the profile's SYNC carries no counter"), std::string::npos)
        << e.what();
  }
}

// The map the tools decode a machine's bus with (candiff, the view, busload --machine).
TEST(FrameMaps, TheMachineMapHasEachCanopenJointsFramesInPlaceOfItsNativeOnes) {
  const std::string native = EXC_SOURCE_DIR "/config/excavator.dbc";
  const std::string encoders = EXC_SOURCE_DIR "/config/devices/cia406_encoders.dbc";
  exc::protocol::FrameMaps maps = exc::protocol::load_frame_maps(native, encoders, {true, false, true});
  const exc::protocol::Dbc d = maps.machine_map();
  EXPECT_EQ(d.find("ENC_BOOM"), nullptr);
  EXPECT_NE(d.find("ENC_ARM"), nullptr);
  EXPECT_EQ(d.find("ENC_BUCKET"), nullptr);
  EXPECT_NE(d.find("ENC_BOOM_TPDO1"), nullptr);
  EXPECT_NE(d.find("ENC_BUCKET_HEARTBEAT"), nullptr);
  EXPECT_EQ(d.find("ENC_ARM_TPDO1"), nullptr);
  EXPECT_EQ(d.find("ENC_BOOM_SRDO"), nullptr) << "an SRDO without the safety option";
  EXPECT_EQ(d.find("ENC_BUCKET_SRDO_INV"), nullptr);
  EXPECT_EQ(maps.srdo_refresh_ms(), (std::array<std::uint16_t, 3>{0, 0, 0}));
  // With the safety option on the bucket: its SRDO pair too, and no other joint's.
  const exc::protocol::FrameMaps safety = exc::protocol::load_frame_maps(native, encoders, {true, false, true}, {false, false, true});
  const exc::protocol::Dbc ds = safety.machine_map();
  EXPECT_EQ(ds.messages.size(), d.messages.size() + 2);
  EXPECT_NE(ds.find("ENC_BUCKET_SRDO"), nullptr);
  EXPECT_NE(ds.find("ENC_BUCKET_SRDO_INV"), nullptr);
  EXPECT_EQ(ds.find("ENC_BOOM_SRDO"), nullptr);
  EXPECT_EQ(safety.srdo_refresh_ms(), (std::array<std::uint16_t, 3>{0, 0, 10}));
  const auto crx = safety.controller_rx();
  EXPECT_NE(std::find(crx.begin(), crx.end(), 0x145u), crx.end()) << "the controller hears the SRDO";
  EXPECT_THROW(exc::protocol::load_frame_maps(native, encoders, {true, false, false}, {false, false, true}),
               std::invalid_argument);  // an SRDO needs a CANopen encoder
  ASSERT_NE(d.find_id(co::kNativeSyncIdBesideCanopen), nullptr);
  EXPECT_EQ(d.find_id(co::kNativeSyncIdBesideCanopen)->size, 6u);
  ASSERT_NE(d.find_id(co::kSyncId), nullptr);
  EXPECT_EQ(d.find_id(co::kSyncId)->size, 0u);
  EXPECT_EQ(d.find_id(co::kNmtId)->name, "NMT");
  const auto rx = maps.plant_rx();
  EXPECT_NE(std::find(rx.begin(), rx.end(), co::kSyncId), rx.end()) << "the encoders hear CiA 301's SYNC";
  // A native machine's map is its DBC.
  EXPECT_EQ(exc::protocol::load_frame_maps(native, "", {}).machine_map().messages.size(),
            exc::protocol::load_dbc(native).messages.size());
  // Two messages on one identifier are refused, both named.
  for (auto& m : maps.encoders->messages)
    if (m.name == "ENC_BOOM_EMCY") m.id = 0x191;
  try {
    (void)maps.machine_map();
    FAIL() << "two messages on 0x191 were taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ENC_BOOM_EMCY has the identifier of VALVE_STATUS"), std::string::npos)
        << e.what();
  }
}

// The bring-up and 20 periods as the DBC decodes them (our generic decoder); the same log is
// written for canmatrix and tshark (tests/devices/check_cia406_log.py) when asked.
TEST(Cia406, TheExchangeDecodesWithTheShippedDbc) {
  Bench b;
  ASSERT_EQ(b.until(State::kOperational), 51);
  b.counts = 65536 + 1234;
  const std::size_t from = b.wire.size();
  for (int k = 0; k < 20; ++k) b.period();
  const exc::protocol::Dbc& dbc = shipped();
  std::size_t decoded = 0, positions = 0;
  for (std::size_t i = 0; i < b.wire.size(); ++i) {
    const Frame& f = b.wire[i];
    const exc::protocol::MessageDef* m = dbc.find_id(f.id);
    ASSERT_NE(m, nullptr) << "frame 0x" << std::hex << f.id << " is not in the DBC";
    ASSERT_EQ(f.len, m->size) << m->name;
    ++decoded;
    if (m->name == "ENC_BOOM_TPDO1" && i >= from) {
      const auto s = exc::protocol::decode_message(*m, std::span<const std::uint8_t>(f.data.data(), f.len));
      ASSERT_EQ(s.size(), 1u);
      EXPECT_NEAR(s[0].value, (65536 + 1234) * 2 * M_PI / 131072 - M_PI, 1e-12);
      ++positions;
    }
  }
  EXPECT_EQ(positions, 20u);
  EXPECT_GT(decoded, 100u);
  EXPECT_TRUE(exc::test::write_exchange_log("EXC_CIA406_LOG", b.wire));
}

// The masters' describe() text: appended in pieces, cut at the buffer's end, always terminated;
// nothing written past it, and nothing at all into an empty buffer.
TEST(TextOut, CutsAtTheBufferEndAndStaysTerminated) {
  std::array<char, 12> buf{};
  buf.fill('#');
  exc::devices::TextOut t(std::span(buf.data(), 8));
  t.add("node %d", 7);
  EXPECT_STREQ(buf.data(), "node 7");
  t.add(": %s", "failed");
  EXPECT_STREQ(buf.data(), "node 7:");  // 7 characters and the terminator
  t.add(" more");
  EXPECT_STREQ(buf.data(), "node 7:");
  EXPECT_EQ(buf[8], '#');
  exc::devices::TextOut none(std::span<char>{});
  none.add("x");
}

}  // namespace
