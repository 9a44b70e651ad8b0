// The DBC format beyond our frame map: Motorola signals, IEEE floats, multiplexing, value
// tables, extended ids without bit 31 (the codec refusing them in the frame map is in
// test_protocol.cpp, with the other binding checks).
// check_dbc_corpus.py compares the same reading with canmatrix on generated files.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "protocol/dbc.hpp"
#include "protocol/dbc_signals.hpp"
#include "protocol/frame_codec.hpp"  // get_raw_unsigned, the reference for Intel

namespace {

using namespace exc::protocol;

SignalDef sig(unsigned start, unsigned length, bool intel, bool is_signed = false) {
  SignalDef s;
  s.name = "S";
  s.start_bit = static_cast<std::uint16_t>(start);
  s.length = static_cast<std::uint8_t>(length);
  s.little_endian = intel;
  s.is_signed = is_signed;
  return s;
}

// A Motorola signal read another way: the payload's 9 bytes from the signal's first byte as one
// 72-bit big-endian number (8 bytes in w, the ninth in x), shifted down to the signal's least
// significant bit.
std::uint64_t motorola_by_word(const std::uint8_t* data, std::size_t size, unsigned msb_position, unsigned length) {
  const unsigned first_byte = msb_position / 8;
  auto byte = [&](unsigned i) -> std::uint64_t { return first_byte + i < size ? data[first_byte + i] : 0u; };
  std::uint64_t w = 0;
  for (unsigned i = 0; i < 8; ++i) w = (w << 8) | byte(i);
  const std::uint64_t x = byte(8);
  const unsigned from_top = msb_position - 8 * first_byte;  // bits of the window above the MSB
  const unsigned shift = 72 - from_top - length;
  const std::uint64_t mask = length == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << length) - 1;
  if (shift >= 8) return (w >> (shift - 8)) & mask;
  return ((w << (8 - shift)) | (x >> shift)) & mask;
}

TEST(DbcSignals, EveryPlacementReadsAsTheIndependentForms) {
  std::mt19937_64 rng(7);
  for (std::size_t size : {std::size_t{8}, std::size_t{64}}) {
    std::vector<std::uint8_t> data(size);
    for (int round = 0; round < 3; ++round) {
      for (auto& b : data) b = static_cast<std::uint8_t>(rng());
      for (unsigned start = 0; start < 8 * size; ++start) {
        for (unsigned length = 1; length <= 64; ++length) {
          const SignalDef intel = sig(start, length, true), moto = sig(start, length, false);
          if (signal_fits(intel, size)) {
            ASSERT_EQ(signal_bits(intel, data), get_raw_unsigned(data.data(), start, length)) << start << "|" << length;
          }
          if (signal_fits(moto, size)) {
            const unsigned msb = 8 * (start / 8) + 7 - start % 8;
            ASSERT_EQ(bit_span(moto).first, msb);
            ASSERT_EQ(signal_bits(moto, data), motorola_by_word(data.data(), size, msb, length)) << start << "|" << length;
          }
        }
      }
    }
  }
}

TEST(DbcSignals, PutThenGetGivesTheBitsBackAndKeepsEveryOtherBit) {
  std::mt19937_64 rng(8);
  std::array<std::uint8_t, 16> data{}, before{};
  for (int n = 0; n < 20000; ++n) {
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    const bool intel = rng() & 1;
    const unsigned length = 1 + rng() % 64;
    const SignalDef s = sig(static_cast<unsigned>(rng() % 128), length, intel);
    if (!signal_fits(s, data.size())) continue;
    before = data;
    const std::uint64_t v = rng() & (length == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << length) - 1);
    put_signal_bits(s, data, v);
    ASSERT_EQ(signal_bits(s, data), v);
    // Exactly the signal's bits changed: writing the old value back restores the payload.
    put_signal_bits(s, data, signal_bits(s, before));
    ASSERT_EQ(data, before);
  }
}

TEST(DbcSignals, RawValuesSignsAndFloats) {
  // Bytes 01 02 03: a 12-bit signed Motorola signal whose MSB is bit 0 of byte 0 takes that bit,
  // then byte 1, then the top 3 bits of byte 2: 1 0000 0010 000 = 2064, i.e. -2032.
  const std::array<std::uint8_t, 8> d{1, 2, 3, 4, 5, 6, 7, 8};
  const SignalDef m = sig(0, 12, false, true);
  EXPECT_EQ(raw_value(m, signal_bits(m, d)).i, -2032);
  SignalDef f = sig(32, 32, true);
  ASSERT_TRUE(signal_fits(f, 8));
  ASSERT_TRUE(signal_fits(m, d.size()));
  f.type = SignalType::kFloat32;
  std::array<std::uint8_t, 8> p{};
  std::uint64_t bits = 0;
  ASSERT_TRUE(bits_of_physical(f, 1.5, bits));
  put_signal_bits(f, p, bits);
  EXPECT_EQ(p[7], 0x3F);  // 1.5f = 0x3FC00000, little-endian in bytes 4..7
  EXPECT_EQ(p[6], 0xC0);
  EXPECT_EQ(raw_value(f, signal_bits(f, p)).f, 1.5);
  SignalDef g = sig(7, 64, false);  // a Motorola 64-bit signal fills 8 bytes from bit 7 (MSB of byte 0)
  ASSERT_TRUE(signal_fits(g, p.size()));
  g.type = SignalType::kFloat64;
  g.factor = 2;
  ASSERT_TRUE(bits_of_physical(g, -3.0, bits));
  put_signal_bits(g, p, bits);
  EXPECT_EQ(physical(g, raw_value(g, signal_bits(g, p))), -3.0);
  EXPECT_FALSE(bits_of_physical(g, std::nan(""), bits));
  // Integers saturate to what the field holds.
  SignalDef s8 = sig(0, 8, true, true);
  ASSERT_TRUE(bits_of_physical(s8, 1000, bits));
  EXPECT_EQ(bits, 0x7Fu);
  ASSERT_TRUE(bits_of_physical(s8, -1000, bits));
  EXPECT_EQ(bits, 0x80u);
  SignalDef u4 = sig(0, 4, true);
  u4.factor = 0.5;
  ASSERT_TRUE(bits_of_physical(u4, 2.6, bits));  // 5.2 raw steps: 5
  EXPECT_EQ(bits, 5u);
}

const char* const kFullDbc =
    "VERSION \"\"\n"
    "NS_ :\n"
    "BS_:\n"
    "BU_: A B A\n"  // a node listed twice is one node
    "VAL_TABLE_ OnOff 0 \"off\" 1 \"on\" ;\n"
    "BO_ 291 Moto: 8 A\n"
    " SG_ Temp : 7|12@0- (0.5,-40) [-100|200] \"degC\" B\n"
    " SG_ Gain : 32|32@1- (1,0) [-1e9|1e9] \"\" B\n"
    "BO_ 419361024 J1939: 8 XXX\n"  // 0x18FEF100 without bit 31
    " SG_ Speed : 8|16@1+ (0.00390625,0) [0|250.996] \"km/h\" B,C\n"  // nodes BU_ does not list
    "BO_ 1024 Wide: 64 A\n"  // over 8 bytes, no VFrameFormat: FD
    " SG_ Last : 504|8@1+ (1,0) [0|255] \"\" B\n"
    "BO_ 512 Simple: 8 A\n"
    " SG_ Page M : 0|8@1+ (1,0) [0|255] \"\" B\n"
    " SG_ P0 m0 : 8|16@1+ (1,0) [0|65535] \"\" B\n"
    " SG_ P1 m1 : 8|8@1+ (1,0) [0|1] \"\" B\n"
    " SG_ Always : 56|8@1+ (1,0) [0|255] \"\" B\n"
    "BO_ 513 Extended: 8 A\n"
    " SG_ Outer M : 0|4@1+ (1,0) [0|15] \"\" B\n"
    " SG_ Inner m2M : 4|4@1+ (1,0) [0|15] \"\" B\n"
    " SG_ Deep m5 : 8|8@1+ (1,0) [0|255] \"\" B\n"
    " SG_ Wide m3 : 16|32@0+ (1,0) [0|4294967295] \"\" B\n"
    " SG_ Dbl m7 : 0|64@1- (1,0) [-1e300|1e300] \"\" B\n"
    "SIG_VALTYPE_ 291 Gain : 1;\n"
    "SIG_VALTYPE_ 513 Dbl : 2;\n"
    "VAL_ 512 P1 0 \"off\" 1 \"on\" ;\n"
    "SG_MUL_VAL_ 513 Inner Outer 2-2;\n"
    "SG_MUL_VAL_ 513 Deep Inner 5-6, 9-9;\n"
    "SG_MUL_VAL_ 513 Wide Outer 3 - 4;\n"  // spaced, as some writers do
    "SG_MUL_VAL_ 513 Dbl Outer 7-7;\n";

std::vector<std::string> carried(const MessageDef& m, std::array<std::uint8_t, 8> data) {
  std::vector<std::string> out;
  for (const DecodedSignal& d : decode_message(m, data)) out.push_back(d.sig->name);
  return out;
}

TEST(DbcFull, EveryFeatureIsReadAndDecodes) {
  const Dbc dbc = parse_dbc(kFullDbc, "full.dbc");
  EXPECT_EQ(dbc.nodes, (std::vector<std::string>{"A", "B"}));
  ASSERT_EQ(dbc.value_tables.size(), 1u);
  EXPECT_EQ(dbc.value_tables[0].values[1].label, "on");

  EXPECT_EQ(dbc.undeclared_nodes, (std::vector<std::string>{"XXX", "C"}));  // kept, and listed
  EXPECT_TRUE(dbc.find("Wide")->fd);
  EXPECT_FALSE(dbc.find("Simple")->fd);
  const MessageDef& moto = *dbc.find("Moto");
  EXPECT_FALSE(moto.find("Temp")->little_endian);
  EXPECT_EQ(moto.find("Gain")->type, SignalType::kFloat32);

  const MessageDef& j = *dbc.find("J1939");
  EXPECT_TRUE(j.extended);
  EXPECT_EQ(j.id, 0x18FEF100u);
  EXPECT_EQ(dbc.find_id(0x18FEF100u, true), &j);

  const MessageDef& simple = *dbc.find("Simple");
  EXPECT_EQ(carried(simple, {0, 1, 2, 0, 0, 0, 0, 9}), (std::vector<std::string>{"Page", "P0", "Always"}));
  EXPECT_EQ(carried(simple, {1, 1, 2, 0, 0, 0, 0, 9}), (std::vector<std::string>{"Page", "P1", "Always"}));
  EXPECT_EQ(carried(simple, {7, 1, 2, 0, 0, 0, 0, 9}), (std::vector<std::string>{"Page", "Always"}));
  const auto p1 = decode_message(simple, std::array<std::uint8_t, 8>{1, 1, 0, 0, 0, 0, 0, 0});
  ASSERT_EQ(p1.size(), 3u);
  ASSERT_NE(p1[1].label, nullptr);
  EXPECT_STREQ(p1[1].label, "on");
  // A short frame still tells its page: the switch fits, so does P1; Always lies beyond it.
  const std::array<std::uint8_t, 2> short_p1{1, 1};
  std::vector<std::string> short_names;
  for (const DecodedSignal& d : decode_message(simple, short_p1)) short_names.push_back(d.sig->name);
  EXPECT_EQ(short_names, (std::vector<std::string>{"Page", "P1"}));
  EXPECT_FALSE(signal_present(simple, *simple.find("P1"), std::span<const std::uint8_t>()));  // no switch: no page

  // Extended: Deep needs Inner in 5..6 or 9, and Inner needs Outer = 2.
  const MessageDef& ext = *dbc.find("Extended");
  EXPECT_EQ(carried(ext, {0x52, 0xAA, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Inner", "Deep"}));
  EXPECT_EQ(carried(ext, {0x92, 0xAA, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Inner", "Deep"}));
  EXPECT_EQ(carried(ext, {0x72, 0xAA, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Inner"}));
  EXPECT_EQ(carried(ext, {0x53, 0xAA, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Wide"}));
  EXPECT_EQ(carried(ext, {0x54, 0, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Wide"}));
  EXPECT_EQ(carried(ext, {0x57, 0, 0, 0, 0, 0, 0, 0}), (std::vector<std::string>{"Outer", "Dbl"}));
  EXPECT_EQ(ext.find("Dbl")->type, SignalType::kFloat64);
  EXPECT_TRUE(ext.find("Inner")->is_multiplexor);
  EXPECT_TRUE(ext.find("Inner")->multiplexed());
}

}  // namespace
