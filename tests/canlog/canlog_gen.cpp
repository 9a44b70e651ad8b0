// canlog_gen: writes a candump -L log of the frame map's traffic (what the bench's bus carries
// each 1 ms period: SYNC, three encoders, VALVE_STATUS, VALVE_CMD, CTRL_STATUS; CTRL_REJECTS
// every 100th), encoded with the codec (valid E2E), values varying from period to period, for the
// canlog tests. Deterministic.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdint>
#include <iostream>

#include "protocol/candump_log.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"

int main(int argc, char** argv) {
  CLI::App app{"canlog_gen: a candump -L log of the frame map's periodic traffic (tests)"};
  std::string out = "-", ifname = "vcan0";
  std::string dbc_path = std::string(EXC_SOURCE_DIR) + "/config/excavator.dbc";
  unsigned cycles = 100, error_frames = 0;
  double start = 1700000000.0;
  app.add_option("-o,--output", out, "Log to write (\"-\": stdout)")->capture_default_str();
  app.add_option("--cycles", cycles, "Periods of 1 ms")->capture_default_str();
  app.add_option("--interface", ifname, "Interface column")->capture_default_str();
  app.add_option("--start", start, "Time of the first frame, s")->capture_default_str();
  app.add_option("--error-frames", error_frames, "Also an error frame (controller, rx passive) every this many periods (0: none)")
      ->capture_default_str();
  app.add_option("--dbc", dbc_path, "Frame map")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    const exc::protocol::Dbc dbc = exc::protocol::load_dbc(dbc_path);
    exc::protocol::FrameCodec codec(dbc);
    exc::protocol::CandumpWriter w(out);
    std::int64_t t = static_cast<std::int64_t>(std::llround(start * 1e6)) * 1000;
    exc::protocol::Frame f;
    auto put = [&](std::int64_t offset_us) {
      f.timestamp_ns = t + offset_us * 1000;
      if (!w.write(f, ifname)) throw std::runtime_error("the writer refused a frame");
    };
    for (unsigned k = 0; k < cycles; ++k, t += 1'000'000) {
      const double s = std::sin(k * 0.01);
      exc::protocol::SyncMsg sync;
      sync.cycle = k;
      codec.encode(sync, f);
      put(0);
      for (int j = 0; j < 3; ++j) {
        exc::protocol::EncoderMsg e;
        e.position_counts = static_cast<std::uint32_t>(65536 + 20000 * s + 1000 * j) & 0x1FFFF;
        e.sync_cycle = k;
        codec.encode(j, e, f);
        put(60 + 15 * j);
      }
      exc::protocol::ValveStatusMsg vs;
      vs.sync_cycle = k;
      for (int j = 0; j < 3; ++j) {
        vs.spool_feedback[static_cast<std::size_t>(j)] = 0.5 * s;
        vs.p_cap_counts[static_cast<std::size_t>(j)] = static_cast<std::uint16_t>(20000 + 100 * k % 30000);
        vs.p_rod_counts[static_cast<std::size_t>(j)] = static_cast<std::uint16_t>(10000 + j);
      }
      codec.encode(vs, f);
      put(120);
      exc::protocol::ValveCmdMsg vc;
      vc.enable = k > 2;
      vc.spool = {0.6 * s, -0.3 * s, 0.1};
      codec.encode(vc, f);
      put(200);
      exc::protocol::CtrlStatusMsg cs;
      cs.mode = 2;
      cs.controller_kind = 1;
      cs.cycle = k;
      cs.overruns = static_cast<std::uint16_t>(k / 1000);
      codec.encode(cs, f);
      put(210);
      if (k % 100 == 99) {
        exc::protocol::CtrlRejectsMsg cr;
        codec.encode(cr, f);
        put(220);
      }
      if (error_frames && k % error_frames == error_frames - 1) {
        f = exc::protocol::Frame{};
        f.flags = exc::protocol::kFrameError;
        f.id = 0x004;  // CAN_ERR_CRTL
        f.len = 8;
        f.data[1] = 0x10;  // CAN_ERR_CRTL_RX_PASSIVE
        put(500);
      }
    }
    w.flush();
  } catch (const std::exception& e) {
    std::cerr << "canlog_gen: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
