// Fuzz target for the device profiles (docs/devices.md): the ECU's sides (Cia406Master,
// J1939ValveMaster) and the plant's devices (Cia406Device, J1939ValveDevice) fed frames the input
// makes, among the frames of a normal bring-up, and CANopen Safety's SrdoConsumer and
// SrdoProducer. The input is a program: byte 0 chooses the profile (mod 3: canopen_cia406,
// j1939_valve, an SRDO; canopen_cia406 then takes a byte whose bit 0 turns the safety option on
// for both sides), then each op, of 1 byte plus its operands:
//   0..3  a frame to the ECU's side: an identifier of the profile (or any 11/29-bit one), any
//         length 0..15, flags toggled, payload from the input
//   4..5  the same to the device
//   6     time passes (1..256 ms in 1 ms periods, the two exchanging their frames each period)
//   7     a SYNC (CANopen) or a period's commands (J1939), with spools from the input
// Invariants, after every op: a failed ECU side stays failed (nothing but start() leaves it);
// CANopen: a position only when operational, no encoder operational with its SRDO failed, no
// SRDO pair without the option; J1939: no command frame without our address, and
// every command blocked unless ready; the driver's spools in [-1, 1], and 0 for a section that
// is latched or when the driver lost its address. SRDO (ops: 0..5 a frame to the consumer, 6
// time passes with the producer's pairs, 7 a restart): a failed consumer stays failed until
// restarted, and gives no value.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "firmware/devices/cia406_master.hpp"
#include "firmware/devices/j1939_valve_master.hpp"
#include "firmware/devices/srdo_consumer.hpp"
#include "plant_sim/devices/cia406_device.hpp"
#include "plant_sim/devices/j1939_valve_device.hpp"
#include "plant_sim/devices/srdo_producer.hpp"
#include "protocol/canopen_safety.hpp"

namespace {

namespace co = exc::protocol::canopen;
namespace j = exc::protocol::j1939;
using exc::protocol::Frame;

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_devices: invariant broken: %s\n", what);
  std::abort();
}

struct Reader {
  const std::uint8_t* p;
  std::size_t n, i = 0;
  bool done() const { return i >= n; }
  std::uint8_t u8() { return i < n ? p[i++] : 0; }
};

Frame frame_from(Reader& r, const std::uint32_t* ids, std::size_t id_count) {
  Frame f;
  const std::uint8_t pick = r.u8();
  if (pick < 200) {
    f.id = ids[pick % id_count];
  } else {
    f.id = static_cast<std::uint32_t>(r.u8()) | static_cast<std::uint32_t>(r.u8()) << 8 |
           static_cast<std::uint32_t>(r.u8() & 0x1F) << 16 | static_cast<std::uint32_t>(r.u8() & 0x1F) << 24;
  }
  if (f.id > 0x7FF) f.flags |= exc::protocol::kFrameExtended;
  const std::uint8_t flags = r.u8();
  if (flags & 0x80) f.flags ^= static_cast<std::uint8_t>(flags & 0x0F);
  f.len = static_cast<std::uint8_t>(r.u8() % 16);
  if (f.len > 8 && !f.fd()) f.len = 8;
  for (unsigned k = 0; k < f.len && k < f.data.size(); ++k) f.data[k] = r.u8();
  return f;
}

// The program's ops 0..6 on an ECU side and a device exchanging their frames; op 7 is the
// profile's own (`own`), and `check` the profile's invariants after every op.
template <class Master, class Device, class Own, class Check>
void run(Reader& r, Master& m, Device& d, std::span<const std::uint32_t> ids, Own own, Check check) {
  std::int64_t t = 0;
  d.power_on(0);
  m.start(0);
  const auto exchange = [&] {
    Frame f;
    for (int guard = 0; guard < 64; ++guard) {
      bool any = false;
      while (m.next_frame(f)) d.on_frame(f, t), any = true;
      while (d.next_frame(f)) m.on_frame(f, t), any = true;
      if (!any) break;
    }
  };
  bool failed = false;
  while (!r.done()) {
    const std::uint8_t op = r.u8() % 8;
    if (op <= 3) {
      m.on_frame(frame_from(r, ids.data(), ids.size()), t);
    } else if (op <= 5) {
      d.on_frame(frame_from(r, ids.data(), ids.size()), t);
    } else if (op == 6) {
      for (int k = 0, n = r.u8() + 1; k < n; ++k) {
        t += 1000;
        m.tick(t);
        d.tick(t);
        exchange();
      }
    } else {
      own(t);
      exchange();
    }
    check();
    if (failed && m.state() != Master::State::kFailed) broken("a failed ECU side left the failed state by itself");
    failed = m.state() == Master::State::kFailed;
  }
}

void cia406(Reader& r) {
  const bool srdo = r.u8() & 1;  // the safety option on both sides
  exc::devices::Cia406Master::Config mc;
  mc.node_id = 0x21;
  if (srdo) {
    mc.srdo = {co::srdo_normal_id(0x21), co::srdo_inverted_id(0x21), 10};
    mc.srdo_tolerance_counts = 66;
  }
  exc::devices::Cia406Master m(mc);
  exc::plant::Cia406Device d({0x21, 5000, {}, srdo, 10});
  const std::uint32_t ids[] = {co::heartbeat_id(0x21), co::sdo_tx_id(0x21),      co::tpdo1_id(0x21),
                               co::emcy_id(0x21),      co::kNmtId,               co::kSyncId,
                               co::sdo_rx_id(0x21),    co::srdo_normal_id(0x21), co::srdo_inverted_id(0x21)};
  const auto sync = [&](std::int64_t t) {
    d.set_position_counts(static_cast<std::uint32_t>(r.u8()) << 9 | r.u8());
    m.on_sync(t);
    d.on_frame(co::sync_frame(), t);
  };
  const auto check = [&] {
    std::uint32_t counts = 0;
    if (m.position(counts) && m.state() != exc::devices::Cia406Master::State::kOperational)
      broken("a CANopen position while not operational");
    if (m.state() == exc::devices::Cia406Master::State::kOperational &&
        m.srdo().state() == exc::devices::SrdoConsumer::State::kFailed)
      broken("a failed SRDO left its encoder operational");
    if (!srdo && m.srdo().counters().pairs != 0) broken("SRDO pairs taken without the safety option");
  };
  run(r, m, d, ids, sync, check);
}

void j1939_valve(Reader& r) {
  exc::devices::J1939ValveMaster::Config mc;
  mc.name.identity = 1000;
  mc.driver_name = j::pack_name(j::Name{2000, 0x7FF, 0, 0, 0x81, 0, 0, 5, false});
  exc::devices::J1939ValveMaster m(mc);
  exc::plant::J1939ValveDevice::Config dc;
  dc.name = j::unpack_name(mc.driver_name);
  exc::plant::J1939ValveDevice d(dc);
  const std::uint32_t ids[] = {j::make_id({6, j::kPgnAddressClaimed, j::kGlobal, 0x80}),
                               j::make_id({6, j::kPgnAddressClaimed, j::kGlobal, 0x90}),
                               j::make_id({6, j::kPgnAddressClaimed, j::kGlobal, j::kNullAddress}),
                               j::make_id({6, j::kPgnRequest, j::kGlobal, 0x80}),
                               j::make_id({3, j::pgn_valve_command(1), j::kGlobal, 0x80}),
                               j::make_id({3, j::pgn_valve_command(2), j::kGlobal, 0x81}),
                               j::make_id({3, j::pgn_valve_estimated_flow(1), j::kGlobal, 0x90}),
                               j::make_id({3, j::pgn_valve_estimated_flow(3), j::kGlobal, 0x90})};
  const auto commands = [&](std::int64_t t) {
    std::array<double, 3> spool{};
    for (double& s : spool) s = (static_cast<int>(r.u8()) - 128) / 100.0;  // beyond -1..1 too
    std::array<Frame, 3> out;
    const std::size_t n = m.commands(spool, out);
    if (n != 0 && m.failure() == exc::devices::J1939ValveMaster::Failure::kAddressLost)
      broken("a command sent without our address");
    for (std::size_t k = 0; k < n; ++k) {
      if (!m.ready() && j::read_valve_command(out[k]).state != j::ValveState::kBlocked)
        broken("a command that is not blocked while not ready");
      d.on_frame(out[k], t);
    }
  };
  const auto check = [&] {
    for (std::size_t s = 0; s < 3; ++s) {
      const double v = d.spool(s);
      if (!(v >= -1 && v <= 1)) broken("a driver spool beyond -1..1");
      if ((d.latched(s) || d.address_lost()) && v != 0) broken("a latched or addressless section moves");
    }
  };
  run(r, m, d, ids, commands, check);
}

// CANopen Safety: the ECU's SrdoConsumer fed the plant's SrdoProducer's pairs, and frames the
// input makes on the pair's identifiers (or any) between them.
void srdo(Reader& r) {
  const std::uint32_t ids[] = {co::srdo_normal_id(0x21), co::srdo_inverted_id(0x21)};
  exc::devices::SrdoConsumer c({ids[0], ids[1], 4, 25000, 5000});
  exc::plant::SrdoProducer p({0x21, ids[0], ids[1], 4, 10000, {}});
  std::int64_t t = 0;
  c.start(t);
  p.start(t);
  bool failed = false;
  while (!r.done()) {
    const std::uint8_t op = r.u8() % 8;
    if (op < 6) {
      c.on_frame(frame_from(r, ids, 2), t);
    } else if (op == 6) {
      const int ms = r.u8() + 1;
      for (int k = 0; k < ms * 10; ++k) {  // 0.1 ms steps
        t += 100;
        const std::array<std::uint8_t, 4> d{r.u8(), r.u8(), r.u8(), r.u8()};
        p.set_data(d);
        p.tick(t);
        for (Frame f; p.next_frame(f);) c.on_frame(f, t);
        c.tick(t);
      }
    } else {
      c.start(t);  // a restart: the only way out of failed
      failed = false;
    }
    std::array<std::uint8_t, 4> v{};
    std::int64_t at = 0;
    const bool failed_now = c.state() == exc::devices::SrdoConsumer::State::kFailed;
    if (failed && !failed_now) broken("a failed SRDO left the failed state by itself");
    if (failed_now && c.value(v, at)) broken("a value from a failed SRDO");
    if (c.value(v, at) && at > t) broken("a value from the future");
    failed = failed_now;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Reader r{data, size};
  switch (r.u8() % 3) {
    case 0: cia406(r); break;
    case 1: j1939_valve(r); break;
    default: srdo(r); break;
  }
  return 0;
}
