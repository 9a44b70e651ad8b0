// Worst-case frame lengths against hand-computed values, and the project DBC's bus load: fits
// the 60 % target as CAN FD with BRS, does not fit as classic CAN.
#include <gtest/gtest.h>

#include <cstdio>

#include "protocol/bus_load.hpp"
#include "protocol/dbc.hpp"

namespace {

using namespace exc::protocol;

TEST(ProtocolBusLoad, ClassicFrameBitsMatchTheHandDerivation) {
  // Davis et al. 2007 eq. 1, standard id: 47 + 8n + floor((34 + 8n - 1) / 4)
  //   n = 8: 47 + 64 + floor(97 / 4) = 47 + 64 + 24 = 135
  //   n = 0: 47 +  0 + floor(33 / 4) = 47 +  0 +  8 =  55
  //   n = 6: 47 + 48 + floor(81 / 4) = 47 + 48 + 20 = 115   (SYNC)
  //   n = 5: 47 + 40 + floor(73 / 4) = 47 + 40 + 18 = 105   (an encoder on classic CAN)
  //   n = 4: 47 + 32 + floor(65 / 4) = 47 + 32 + 16 =  95   (OPERATOR_CMD)
  // extended id: 67 + 8n + floor((54 + 8n - 1) / 4)
  //   n = 8: 67 + 64 + floor(117 / 4) = 67 + 64 + 29 = 160
  //   n = 0: 67 +  0 + floor(53 / 4)  = 67 +  0 + 13 =  80
  EXPECT_EQ(classic_frame_bits(8, false), 135u);
  EXPECT_EQ(classic_frame_bits(0, false), 55u);
  EXPECT_EQ(classic_frame_bits(6, false), 115u);
  EXPECT_EQ(classic_frame_bits(5, false), 105u);
  EXPECT_EQ(classic_frame_bits(4, false), 95u);
  EXPECT_EQ(classic_frame_bits(8, true), 160u);
  EXPECT_EQ(classic_frame_bits(0, true), 80u);
  EXPECT_DOUBLE_EQ(classic_frame_time_s(8, false, 1e6), 135e-6);
  EXPECT_DOUBLE_EQ(classic_frame_time_s(8, false, 500e3), 270e-6);
}

TEST(ProtocolBusLoad, FdFrameBitsMatchTheHandDerivation) {
  // Nominal part, standard id: 17 + floor(16 / 4) + 13 = 17 + 4 + 13 = 34 for every n.
  // Data part: (5 + 8n) + ceil((5 + 8n) / 4) + 4 + CRC + ceil((4 + CRC) / 4)
  //   n =  5:  45 + 12 + 4 + 17 + 6 =  84
  //   n =  8:  69 + 18 + 4 + 17 + 6 = 114
  //   n = 12: 101 + 26 + 4 + 17 + 6 = 154   (VALVE_CMD)
  //   n = 16: 133 + 34 + 4 + 17 + 6 = 194
  //   n = 20: 165 + 42 + 4 + 21 + 7 = 239   (CRC 21 above 16 bytes)
  //   n = 24: 197 + 50 + 4 + 21 + 7 = 279   (CTRL_REJECTS)
  //   n = 32: 261 + 66 + 4 + 21 + 7 = 359   (VALVE_STATUS, CTRL_STATUS)
  //   n = 64: 517 + 130 + 4 + 21 + 7 = 679
  //   n =  0:   5 +  2 + 4 + 17 + 6 =  34
  struct Case {
    unsigned n, data;
  };
  for (const Case c : {Case{5, 84}, Case{8, 114}, Case{12, 154}, Case{16, 194}, Case{20, 239}, Case{24, 279},
                       Case{32, 359}, Case{64, 679}, Case{0, 34}}) {
    const FdFrameBits b = fd_frame_bits(c.n, false);
    EXPECT_EQ(b.nominal, 34u) << c.n;
    EXPECT_EQ(b.data, c.data) << c.n;
  }
  // Extended id: 36 + floor(35 / 4) + 13 = 36 + 8 + 13 = 57 at the nominal rate.
  EXPECT_EQ(fd_frame_bits(8, true).nominal, 57u);
  EXPECT_EQ(fd_frame_bits(8, true).data, 114u);
  // 5 bytes with BRS at 1 / 5 Mbit/s: 34 / 1e6 + 84 / 5e6 = 34 us + 16.8 us = 50.8 us;
  // without BRS all 118 bits at 1 Mbit/s.
  EXPECT_NEAR(fd_frame_time_s(5, false, true, 1e6, 5e6), 50.8e-6, 1e-12);
  EXPECT_NEAR(fd_frame_time_s(5, false, false, 1e6, 5e6), 118e-6, 1e-12);
}

TEST(ProtocolBusLoad, ClassicSegmentationCountsFrames) {
  // ceil((n - 2) / 6) 8-byte frames above 8 bytes, each with its own 2-byte E2E header.
  for (unsigned n = 0; n <= 8; ++n) EXPECT_EQ(classic_frames_for(n), 1u) << n;
  EXPECT_EQ(classic_frames_for(12), 2u);  // 10 content bytes
  EXPECT_EQ(classic_frames_for(14), 2u);  // 12
  EXPECT_EQ(classic_frames_for(16), 3u);  // 14
  EXPECT_EQ(classic_frames_for(20), 3u);  // 18
  EXPECT_EQ(classic_frames_for(24), 4u);  // 22 (CTRL_REJECTS)
  EXPECT_EQ(classic_frames_for(32), 5u);  // 30 (VALVE_STATUS, CTRL_STATUS)
  EXPECT_EQ(classic_frames_for(64), 11u);  // 62
}

TEST(ProtocolBusLoad, ProjectDbcFitsSixtyPercentAsFdButNotAsClassic) {
  const Dbc dbc = load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc");
  const BusLoad l = compute_bus_load(dbc, dbc.bitrate, dbc.data_bitrate);
  std::printf("project DBC worst-case bus load: as mapped (FD+BRS) %.4f %%, all classic CAN %.4f %%\n", 100 * l.load,
              100 * l.classic_load);
  // By hand, per 1 ms. FD frame: 34 bits (34 us) at the nominal 1 Mbit/s, then the data part
  // (5 + 8n) + ceil((5 + 8n) / 4) + 4 + CRC + ceil((4 + CRC) / 4) bits at 5 Mbit/s (CRC 17 bits
  // up to 16 bytes, 21 above):
  //   SYNC (classic 6 bytes, 115 bits at 1 Mbit/s)                                  115     us
  //   3 encoders (8 bytes: 69 + 18 + 4 + 17 + 6 = 114 bits, 34 + 22.8 = 56.8 us)  3 x 56.8 = 170.4
  //   VALVE_STATUS (32 bytes: 261 + 66 + 4 + 21 + 7 = 359 bits, 34 + 71.8)           105.8
  //   VALVE_CMD (12 bytes: 101 + 26 + 4 + 17 + 6 = 154 bits, 34 + 30.8)               64.8
  //   CTRL_STATUS (20 bytes: 165 + 42 + 4 + 21 + 7 = 239 bits, 34 + 47.8)             81.8
  //   CTRL_TELEMETRY (64 bytes: 517 + 130 + 4 + 21 + 7 = 679 bits, 169.8 us) per 10 ms 16.98
  //   CTRL_REJECTS (24 bytes: 197 + 50 + 4 + 21 + 7 = 279 bits, 89.8 us) per 100 ms    0.898
  //   OPERATOR_CMD (classic 4 bytes, 95 us) per 50 ms                                  1.9
  //   sum 557.578 us per ms = 55.7578 %.
  // Classic CAN, every message in 8-byte frames of 135 us (ceil((n - 2) / 6) frames above 8
  // bytes): SYNC 115 + 3 encoders x 135 + VALVE_STATUS (30 content bytes) 5 x 135 + VALVE_CMD
  // 2 x 135 + CTRL_STATUS 3 x 135 + CTRL_TELEMETRY 11 x 135 / 10 + CTRL_REJECTS 4 x 135 / 100
  // + 95 / 50
  //   = 115 + 405 + 675 + 270 + 405 + 148.5 + 5.4 + 1.9 = 2025.8 us per ms = 202.58 %.
  EXPECT_NEAR(100 * l.load, 55.7578, 1e-9);
  EXPECT_NEAR(100 * l.classic_load, 202.58, 1e-9);
  // The event-driven job messages at their minimum gap of 10 ms (GenMsgDelayTime):
  //   JOB_HEADER (48 bytes: 389 + 98 + 4 + 21 + 7 = 519 bits, 34 + 103.8 = 137.8 us)
  //   JOB_POINTS (32 bytes: 105.8 us as VALVE_STATUS), JOB_ACK (12 bytes: 64.8 us as VALVE_CMD)
  //   = 308.4 us per 10 ms = 3.084 %; with the periodic 58.8418 %.
  EXPECT_NEAR(100 * l.event_load, 3.084, 1e-9);
  EXPECT_NEAR(100 * l.worst_case(), 58.8418, 1e-9);
  EXPECT_LE(l.worst_case(), 0.60);
  EXPECT_LE(l.load, 0.60);
  EXPECT_GT(l.classic_load, 0.60);
  ASSERT_EQ(l.messages.size(), dbc.messages.size());
  EXPECT_EQ(l.messages[0].name, "OPERATOR_CMD");
  EXPECT_TRUE(l.messages[0].periodic);  // the operator's heartbeat, every 50 ms
  EXPECT_NEAR(l.messages[0].load, 95e-6 / 50e-3, 1e-12);
  EXPECT_EQ(l.messages[5].classic_frames, 5u);  // VALVE_STATUS: 30 content bytes in 6-byte pieces
  EXPECT_THROW(compute_bus_load(dbc, 0, 5e6), std::invalid_argument);
}

}  // namespace
