#pragma once
// The canopen_cia406 profile's two sides on one ideal bus, 1 ms periods: the ECU's
// Cia406Master and the plant's Cia406Device, for the device tests (test_cia406, test_cia406_srdo).
#include <cstdint>
#include <string>
#include <vector>

#include "firmware/devices/cia406_master.hpp"
#include "plant_sim/devices/cia406_device.hpp"
#include "protocol/canopen.hpp"

namespace exc::test {

using devices::Cia406Master;
using plant::Cia406Device;
using protocol::Frame;
using State = Cia406Master::State;
namespace co = protocol::canopen;

inline constexpr std::uint8_t kNode = 0x21;
inline constexpr std::int64_t kPeriodUs = 1000;

// Master and device on one bus: every frame either sends reaches the other at once.
struct Bench {
  Cia406Master master;
  Cia406Device device;
  std::int64_t t_us = 0;
  std::vector<Frame> wire;  // every frame, in bus order
  std::uint32_t counts = 0;
  bool deliver_tpdo = true;
  std::int64_t tpdo_delay_us = 0;  // TPDO1s arrive this late
  std::uint8_t sync_bytes = 0;     // CiA 301's SYNC (0); 1: one with a counter; 6: our frame map's

  explicit Bench(Cia406Device::Misbehaviour bad = {}, Cia406Master::Config mc = {}, std::int64_t boot_us = 50000)
      : Bench(Cia406Device::Config{kNode, boot_us, bad}, mc) {}
  Bench(const Cia406Device::Config& dc, Cia406Master::Config mc)
      : master([&] {
          mc.node_id = kNode;
          return mc;
        }()),
        device(dc) {
    device.power_on(0);
    master.start(0);
  }
  void exchange() {
    for (bool any = true; any;) {
      any = false;
      Frame f;
      while (master.next_frame(f)) {
        wire.push_back(f);
        device.on_frame(f, t_us);
        any = true;
      }
      while (device.next_frame(f)) {
        wire.push_back(f);
        if (f.id == co::tpdo1_id(kNode) && (!deliver_tpdo || tpdo_delay_us)) {
          if (deliver_tpdo) master.on_frame(f, t_us + tpdo_delay_us);
        } else {
          master.on_frame(f, t_us);
        }
        any = true;
      }
    }
  }
  // One period: the timeouts, the SYNC (the encoder samples `counts`), the answers.
  void period() {
    t_us += kPeriodUs;
    master.tick(t_us);
    device.tick(t_us);
    exchange();
    device.set_position_counts(counts);
    Frame sync = co::sync_frame(static_cast<std::uint8_t>(sync_bytes ? t_us / kPeriodUs % 240 + 1 : 0));
    sync.len = sync_bytes;
    wire.push_back(sync);
    master.on_sync(t_us);
    device.on_frame(sync, t_us);
    exchange();
  }
  // Periods until the master's state is `s` (or `limit` periods): the periods it took.
  int until(State s, int limit = 5000) {
    for (int k = 1; k <= limit; ++k) {
      period();
      if (master.state() == s) return k;
    }
    return -1;
  }
  std::string describe() const {
    char buf[200];
    master.describe(buf);
    return buf;
  }
};

// One expedited SDO download to a booted device, answered at once: 0, or the abort code.
inline std::uint32_t sdo_download(Cia406Device& d, const co::SdoEntry& e, std::int64_t t_us) {
  d.on_frame(co::sdo_download_frame(d.node_id(), e), t_us);
  Frame a;
  co::SdoFields r;
  if (!d.next_frame(a) || !co::read_sdo(a, r)) return ~0u;
  return r.command == co::kSdoAbort ? r.data : 0u;
}
// One expedited SDO upload: the answer (its command says whether it is an abort).
inline co::SdoFields sdo_upload(Cia406Device& d, std::uint16_t index, std::uint8_t sub, std::int64_t t_us) {
  d.on_frame(co::sdo_upload_request_frame(d.node_id(), index, sub), t_us);
  Frame a;
  co::SdoFields r;
  if (d.next_frame(a)) co::read_sdo(a, r);
  return r;
}

}  // namespace exc::test
