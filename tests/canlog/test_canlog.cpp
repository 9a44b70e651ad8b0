// describe_frame / same_frame / describe_difference against frames of the codec: the physical
// values printed are the ones encoded (to the DBC's step), the unit is there, the E2E header is
// named, and a difference names the signal with both values.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "tools/canlog/log_decode.hpp"

namespace {

using exc::canlog::describe_difference;
using exc::canlog::describe_frame;
using exc::canlog::same_frame;
using namespace exc::protocol;

const Dbc& dbc() {
  static const Dbc d = load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  return d;
}

// The number after "key" (e.g. "Spool1=") in text; NaN when absent.
double value_after(const std::string& text, const std::string& key) {
  const std::size_t p = text.find(key);
  if (p == std::string::npos) return std::nan("");
  return std::stod(text.substr(p + key.size()));
}

double factor_of(const char* message, const char* signal) { return dbc().find(message)->find(signal)->factor; }

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::string hex2(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02X", v);
  return b;
}
std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v);
  return b;
}
// The E2E CRC of a frame as a reader shows it: P01's CRC-8 in byte 0, P05's CRC-16 in bytes
// 0..1 (little-endian), with the CRC signal's width.
std::string crc_of(const Frame& f) {
  const MessageDef* m = dbc().find_id(f.id);
  return m != nullptr && m->e2e_profile == 5 ? hex4(f.data[0] | f.data[1] << 8u) : hex2(f.data[0]);
}

TEST(DescribeFrame, ValveCmdShowsEverySignalAsEncoded) {
  FrameCodec tx(dbc()), rx(dbc());
  ValveCmdMsg m;
  m.enable = true;
  m.spool = {0.25, -0.5, 0.1234};
  Frame f;
  ASSERT_TRUE(tx.encode(m, f));
  Decoded d;
  ASSERT_EQ(rx.decode(f, d), Reject::kNone);
  const std::string s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("VALVE_CMD 0x201 FD+BRS [12] ", 0), 0u) << s;
  EXPECT_NE(s.find("Enable=1"), std::string::npos) << s;
  const double step = factor_of("VALVE_CMD", "Spool1");
  for (int j = 0; j < 3; ++j) {
    const std::string key = "Spool" + std::to_string(j + 1) + "=";
    const double printed = value_after(s, key);
    // Printed to half a step: the decoded value, and the one encoded to within one step.
    EXPECT_NEAR(printed, d.valve_cmd.spool[static_cast<std::size_t>(j)], step / 2) << s;
    EXPECT_NEAR(printed, m.spool[static_cast<std::size_t>(j)], step) << s;
  }
  EXPECT_NE(s.find("CRC=" + crc_of(f) + " "), std::string::npos) << s;  // P05: the 16-bit CRC
  EXPECT_EQ(s.find("bad"), std::string::npos) << s;
  EXPECT_NE(s.find("AliveCounter=0"), std::string::npos) << s;
  // The E2E header comes after the message's own signals.
  EXPECT_LT(s.find("Spool3="), s.find("CRC="));
  EXPECT_LT(s.find("CRC="), s.find("AliveCounter="));
}

TEST(DescribeFrame, EncoderPositionInRadiansAndCounter) {
  FrameCodec tx(dbc());
  EncoderMsg e;
  e.position_counts = 100000;
  e.status = 1;
  Frame f;
  ASSERT_TRUE(tx.encode(1, e, f));  // counter 0
  ASSERT_TRUE(tx.encode(1, e, f));  // counter 1
  const std::string s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("ENC_ARM 0x182 FD+BRS [8] ", 0), 0u) << s;
  const SignalDef* pos = dbc().find("ENC_ARM")->find("Position");
  const double want = 100000 * pos->factor + pos->offset;
  EXPECT_NEAR(value_after(s, "Position="), want, pos->factor / 2) << s;
  EXPECT_NE(s.find(" rad"), std::string::npos) << s;
  EXPECT_NE(s.find("Status=1"), std::string::npos) << s;
  EXPECT_NE(s.find("AliveCounter=1"), std::string::npos) << s;
  EXPECT_EQ(s.find("out of range"), std::string::npos) << s;
  f.data[2] = 255;  // P05's 8-bit counter: every value is in range
  ASSERT_TRUE(e2e_reprotect(dbc(), f, 255));
  EXPECT_NE(describe_frame(dbc(), f).find("AliveCounter=255"), std::string::npos);
  EXPECT_EQ(describe_frame(dbc(), f).find("out of range"), std::string::npos);
  Frame sync;
  ASSERT_TRUE(tx.encode(SyncMsg{1}, sync));
  sync.data[1] |= 0x0F;  // P01 alive counter 15: never sent, outside the DBC's 0..14
  EXPECT_NE(describe_frame(dbc(), sync).find("AliveCounter=15 (out of range)"), std::string::npos);
}

TEST(DescribeFrame, PressuresInPascalAndTimesInSeconds) {
  FrameCodec tx(dbc());
  ValveStatusMsg vs;
  vs.p_cap_counts = {1000, 40000, 65535};
  vs.p_rod_counts = {1, 2, 3};
  vs.spool_feedback = {-1, 0, 1};
  Frame f;
  ASSERT_TRUE(tx.encode(vs, f));
  std::string s = describe_frame(dbc(), f);
  const double pf = factor_of("VALVE_STATUS", "PressureCap1");
  EXPECT_NEAR(value_after(s, "PressureCap2="), 40000 * pf, pf / 2) << s;
  EXPECT_NEAR(value_after(s, "PressureCap3="), 65535 * pf, pf / 2) << s;
  EXPECT_NE(s.find("PressureRod1=" + std::to_string(static_cast<long>(std::lround(pf))) + " Pa"), std::string::npos) << s;
  EXPECT_NEAR(value_after(s, "SpoolFeedback1="), -1.0, 1e-9) << s;
  EXPECT_NEAR(value_after(s, "SpoolFeedback3="), 1.0, 1e-9) << s;
  // The 32-byte status: the SYNC it answers, the last command acted on and the command counts.
  EXPECT_EQ(s.rfind("VALVE_STATUS 0x191 FD+BRS [32] ", 0), 0u) << s;
  vs.sync_cycle = 0x1FF;  // low 7 bits on the wire
  vs.last_cmd_cycle = 0x1ABCD;  // low 16 bits
  vs.counts = {1, 2, 3, 4, 5, 6, 255};
  ASSERT_TRUE(tx.encode(vs, f));
  s = describe_frame(dbc(), f);
  EXPECT_NE(s.find("SyncCycle=127 "), std::string::npos) << s;
  EXPECT_NE(s.find("LastCmdCycle=43981 "), std::string::npos) << s;
  EXPECT_NE(s.find("CmdStale=1 "), std::string::npos) << s;
  EXPECT_NE(s.find("CmdInvalid=6 "), std::string::npos) << s;
  EXPECT_NE(s.find("Trips=255 "), std::string::npos) << s;
  EXPECT_EQ(s.find("out of range"), std::string::npos) << s;

  CtrlStatusMsg cs;
  cs.mode = 2;
  cs.cycle = 123456;
  ASSERT_TRUE(tx.encode(cs, f));
  s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("CTRL_STATUS 0x701 FD+BRS [20] ", 0), 0u) << s;
  EXPECT_NE(s.find("Cycle=123456 "), std::string::npos) << s;
  EXPECT_NE(s.find("Mode=2 "), std::string::npos) << s;

  CtrlTelemetryMsg tm;
  tm.exec_time_s = 42.3e-6;
  tm.eps = {-0.00123, 0, 0};
  ASSERT_TRUE(tx.encode(tm, f));
  s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("CTRL_TELEMETRY 0x703 FD+BRS [64] ", 0), 0u) << s;
  EXPECT_NEAR(value_after(s, "ExecTime="), 42.3e-6, 0.5e-7) << s;
  EXPECT_NE(s.find("ExecTime=0.0000423 s"), std::string::npos) << s;
  EXPECT_NE(s.find("EpsN=-0.00123 m"), std::string::npos) << s;
}

TEST(DescribeFrame, ClassicSync) {
  FrameCodec tx(dbc());
  SyncMsg m;
  m.cycle = 4000000000u;
  Frame f;
  ASSERT_TRUE(tx.encode(m, f));
  const std::string s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("SYNC 0x080 [6] Cycle=4000000000 CRC=", 0), 0u) << s;
}

TEST(DescribeFrame, UnknownIdsRemoteAndErrorFrames) {
  Frame f;
  f.id = 0x123;
  f.len = 4;
  f.data = {0xDE, 0xAD, 0xBE, 0xEF};
  EXPECT_EQ(describe_frame(dbc(), f), "0x123 [4] DEADBEEF");
  f.flags = kFrameExtended | kFrameFd;
  f.id = 0x1ABCDEF0;
  f.len = 12;
  EXPECT_EQ(describe_frame(dbc(), f), "0x1ABCDEF0 ext FD [12] DEADBEEF0000000000000000");
  Frame r;
  r.id = 0x080;
  r.flags = kFrameRtr;
  r.len = 6;
  EXPECT_EQ(describe_frame(dbc(), r), "SYNC 0x080 RTR [6]");
  Frame e;
  e.flags = kFrameError;
  e.id = 0x004;
  e.len = 8;
  e.data[1] = 0x10;
  EXPECT_EQ(describe_frame(dbc(), e), "error frame 0x004 controller(rx-passive) [8] 0010000000000000");
  e.id = 0x040;
  e.data[1] = 0;
  EXPECT_EQ(describe_frame(dbc(), e), "error frame 0x040 bus-off [8] 0000000000000000");
  EXPECT_EQ(exc::canlog::message_name(dbc(), e), "error frame");
}

TEST(DescribeFrame, BadCrcWrongLengthAndFormatAreSaid) {
  FrameCodec tx(dbc());
  ValveCmdMsg m;
  m.spool = {0.1, 0.2, 0.3};
  Frame f;
  ASSERT_TRUE(tx.encode(m, f));
  const std::string good = crc_of(f);
  f.data[1] ^= 0x01;  // the CRC-16's high byte
  std::string s = describe_frame(dbc(), f);
  EXPECT_NE(s.find("CRC=" + crc_of(f) + " (bad, expected " + good + ")"), std::string::npos) << s;
  f.data[1] ^= 0x01;
  f.data[5] ^= 0x10;  // a payload bit: the same CRC field, now bad
  s = describe_frame(dbc(), f);
  EXPECT_NE(s.find("CRC=" + good + " (bad, expected "), std::string::npos) << s;
  f.data[5] ^= 0x10;

  Frame sync;  // P01: the CRC-8
  ASSERT_TRUE(tx.encode(SyncMsg{9}, sync));
  const std::string sync_good = crc_of(sync);
  sync.data[0] ^= 0x01;
  s = describe_frame(dbc(), sync);
  EXPECT_NE(s.find("CRC=" + crc_of(sync) + " (bad, expected " + sync_good + ")"), std::string::npos) << s;

  f.len = 8;  // Spool2 and Spool3 no longer fit
  s = describe_frame(dbc(), f);
  EXPECT_NE(s.find("[8] (DBC: 12 bytes FD+BRS)"), std::string::npos) << s;
  EXPECT_NE(s.find("Spool1="), std::string::npos) << s;
  EXPECT_EQ(s.find("Spool2="), std::string::npos) << s;
  EXPECT_NE(s.find("(2 signals beyond the data)"), std::string::npos) << s;
  EXPECT_EQ(s.find("bad"), std::string::npos) << s;  // no CRC verdict on a frame of the wrong length

  f.len = 12;
  f.flags = kFrameFd;  // the right length, BRS missing where the DBC says FD+BRS
  s = describe_frame(dbc(), f);
  EXPECT_EQ(s.rfind("VALVE_CMD 0x201 FD [12] (DBC: 12 bytes FD+BRS)", 0), 0u) << s;
}

TEST(SameFrame, ComparesIdFlagsLengthAndDataOnly) {
  FrameCodec tx(dbc());
  SyncMsg m;
  m.cycle = 7;
  Frame a;
  ASSERT_TRUE(tx.encode(m, a));
  Frame b = a;
  b.timestamp_ns = 123456789;
  b.data[10] = 0x55;  // beyond len
  EXPECT_TRUE(same_frame(a, b));
  EXPECT_EQ(describe_difference(dbc(), a, b), "");
  b.data[5] ^= 1;
  EXPECT_FALSE(same_frame(a, b));
  b = a;
  b.flags |= kFrameFd;
  EXPECT_FALSE(same_frame(a, b));
  b = a;
  b.len = 5;
  EXPECT_FALSE(same_frame(a, b));
  b = a;
  b.id = 0x081;
  EXPECT_FALSE(same_frame(a, b));
}

TEST(DescribeDifference, OneRawStepOfOneSpoolAndTheCrc) {
  FrameCodec ca(dbc()), cb(dbc());  // same counters on both sides
  const double step = factor_of("VALVE_CMD", "Spool2");
  ValveCmdMsg m;
  m.enable = true;
  m.spool = {0.25, 0.25, 0.0};
  Frame a, b;
  ASSERT_TRUE(ca.encode(m, a));
  m.spool[1] = 0.25 + step;
  ASSERT_TRUE(cb.encode(m, b));
  const std::string diff = describe_difference(dbc(), a, b);
  const auto l = lines(diff);
  ASSERT_EQ(l.size(), 2u) << diff;
  EXPECT_EQ(l[0].rfind("  Spool2: ", 0), 0u) << diff;
  // Physical values with their raw values: 8192 -> 8193 (0.25 * 32767 rounds to 8192).
  EXPECT_NE(l[0].find("(raw 8192) -> "), std::string::npos) << diff;
  EXPECT_NE(l[0].find("(raw 8193)"), std::string::npos) << diff;
  const double va = std::stod(l[0].substr(10));
  const double vb = std::stod(l[0].substr(l[0].find("-> ") + 3));
  EXPECT_NEAR(va, 8192 * step, step / 2);
  EXPECT_NEAR(vb, 8193 * step, step / 2);
  EXPECT_LT(va, vb);  // one step apart is visible in the printed values
  EXPECT_EQ(l[1], "  CRC: " + crc_of(a) + " -> " + crc_of(b)) << diff;
}

TEST(DescribeDifference, UnitsFlagsLengthAndUncoveredBits) {
  FrameCodec ca(dbc()), cb(dbc());
  EncoderMsg e;
  e.position_counts = 1000;
  Frame a, b;
  ASSERT_TRUE(ca.encode(0, e, a));
  e.position_counts = 1001;
  ASSERT_TRUE(cb.encode(0, e, b));
  std::string diff = describe_difference(dbc(), a, b);
  EXPECT_NE(diff.find("  Position: "), std::string::npos) << diff;
  EXPECT_NE(diff.find(" rad (raw 1000) -> "), std::string::npos) << diff;
  EXPECT_NE(diff.find(" rad (raw 1001)\n"), std::string::npos) << diff;

  b = a;
  b.flags = kFrameFd;  // BRS lost
  diff = describe_difference(dbc(), a, b);
  EXPECT_EQ(diff, "  flags: FD+BRS -> FD\n");

  b = a;
  b.len = 12;  // longer than the DBC's 8: the extra bytes are outside every signal
  b.data[10] = 0xAA;
  diff = describe_difference(dbc(), a, b);
  EXPECT_NE(diff.find("  bits outside the signals: data "), std::string::npos) << diff;
  EXPECT_NE(diff.find("  length: 8 -> 12\n"), std::string::npos) << diff;

  FrameCodec cc(dbc()), cd(dbc());
  ValveCmdMsg v;
  ASSERT_TRUE(cc.encode(v, a));
  ASSERT_TRUE(cd.encode(v, b));
  b.data[3] |= 0x80;  // bit 31: between DriverReset (bit 25) and SyncCycle (bit 32)
  ASSERT_TRUE(e2e_reprotect(dbc(), b, b.data[2]));  // a valid CRC over it
  diff = describe_difference(dbc(), a, b);
  EXPECT_NE(diff.find("  bits outside the signals: data "), std::string::npos) << diff;
}

TEST(DescribeDifference, DifferentMessagesAreBothDescribed) {
  FrameCodec tx(dbc());
  EncoderMsg e;
  Frame a, b;
  ASSERT_TRUE(tx.encode(0, e, a));
  ASSERT_TRUE(tx.encode(1, e, b));
  const std::string diff = describe_difference(dbc(), a, b);
  const auto l = lines(diff);
  ASSERT_EQ(l.size(), 2u) << diff;
  EXPECT_EQ(l[0], "  a: " + describe_frame(dbc(), a));
  EXPECT_EQ(l[1], "  b: " + describe_frame(dbc(), b));
  EXPECT_EQ(l[0].rfind("  a: ENC_BOOM 0x181", 0), 0u);
  EXPECT_EQ(l[1].rfind("  b: ENC_ARM 0x182", 0), 0u);

  Frame u = a;
  u.id = 0x123;
  u.flags = 0;
  Frame w = u;
  w.data[2] ^= 0xFF;
  EXPECT_EQ(describe_difference(dbc(), u, w).rfind("  data: ", 0), 0u);
}



// Another vendor's DBC: a Motorola signal, an IEEE float, a value label and a multiplexed
// message, each shown as the frame carries it.
const char* const kVendorDbc =
    "VERSION \"\"\n"
    "BU_: A B\n"
    "BO_ 291 Moto: 8 A\n"
    " SG_ Temp : 7|12@0- (0.5,-40) [-100|200] \"degC\" B\n"
    " SG_ Gain : 32|32@1- (1,0) [-1e9|1e9] \"\" B\n"
    "BO_ 512 Paged: 8 A\n"
    " SG_ Page M : 0|8@1+ (1,0) [0|255] \"\" B\n"
    " SG_ P0 m0 : 8|16@1+ (1,0) [0|65535] \"\" B\n"
    " SG_ P1 m1 : 8|8@1+ (1,0) [0|1] \"\" B\n"
    "SIG_VALTYPE_ 291 Gain : 1;\n"
    "VAL_ 512 P1 0 \"off\" 1 \"on\" ;\n";

Frame frame_of(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

TEST(DescribeFrame, AnyDbcMotorolaFloatsLabelsAndMultiplexing) {
  const Dbc vendor = parse_dbc(kVendorDbc, "vendor.dbc");
  // Temp: byte 0 and the top nibble of byte 1 = 0x0AB0 >> 4 = 171: 171 x 0.5 - 40 = 45.5.
  // Gain: 1.5f = 0x3FC00000 little-endian in bytes 4..7.
  EXPECT_EQ(describe_frame(vendor, frame_of(291, {0x0A, 0xB0, 0, 0, 0x00, 0x00, 0xC0, 0x3F})),
            "Moto 0x123 [8] Temp=45.5 degC Gain=1.5");
  EXPECT_EQ(describe_frame(vendor, frame_of(512, {1, 1, 0, 0, 0, 0, 0, 0})), "Paged 0x200 [8] Page=1 P1=1 \"on\"");
  EXPECT_EQ(describe_frame(vendor, frame_of(512, {0, 0x34, 0x12, 0, 0, 0, 0, 0})), "Paged 0x200 [8] Page=0 P0=4660");
  // Another page: only the multiplexor, and the difference says which signals each carried.
  EXPECT_EQ(describe_frame(vendor, frame_of(512, {9, 1, 0, 0, 0, 0, 0, 0})), "Paged 0x200 [8] Page=9");
  const std::string d = describe_difference(vendor, frame_of(512, {1, 1, 0, 0, 0, 0, 0, 0}), frame_of(512, {0, 1, 0, 0, 0, 0, 0, 0}));
  EXPECT_NE(d.find("Page: 1 (raw 1) -> 0 (raw 0)"), std::string::npos) << d;
  EXPECT_NE(d.find("P1: 1 \"on\" (raw 1) -> (absent)"), std::string::npos) << d;
  EXPECT_NE(d.find("P0: (absent) -> 1 (raw 1)"), std::string::npos) << d;
}

}  // namespace
