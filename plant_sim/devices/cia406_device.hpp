#pragma once
// A CiA 406 absolute encoder as the plant simulates it (the canopen_cia406 device profile,
// docs/devices.md): CiA 301 NMT slave, heartbeat producer, expedited SDO server over the
// object dictionary below, and TPDO1 sent on each SYNC while operational (transmission type 1)
// with the position value 0x6004. Frames are pushed in and pulled out by the caller; time
// comes with each call (integer us). The misbehaviours an integrator meets (never leaving
// pre-operational, an SDO abort, a wrong PDO length, a heartbeat that stops, a restart) are
// options, for the tests of the ECU's side.
//
// Object dictionary (what the ECU's start-up writes, and what a CiA 406 encoder reads back):
//   0x1000:00 device type        U32 ro  0x00010196 (CiA 406, single-turn absolute rotary)
//   0x1007:00 SYNC window (us)    U32 rw  0 (none)
//   0x1017:00 heartbeat (ms)      U16 rw  0 (off until written)
//   0x1018:01 vendor id           U32 ro
//   0x1019:00 SYNC counter overflow U8 rw 0 (SYNC without data), or 2..240 (SYNC with a counter)
//   0x1800:01 TPDO1 COB-ID        U32 rw  0x180 + node id (bit 31: not valid)
//   0x1800:02 transmission type   U8  rw  1 (every SYNC); 0xFE/0xFF (event) are refused
//   0x1A00:00 mapped objects      U8  rw  1; written only while TPDO1 is not valid
//   0x1A00:01 first mapping       U32 rw  0x60040020; only 0x6004 (32 bits) can be mapped
//   0x6000:00 operating params    U16 rw  bit 0 direction, bit 2 scaling
//   0x6001:00 counts per rev      U32 rw  1..2^31
//   0x6002:00 total range         U32 rw  must equal 0x6001 (single turn)
//   0x6004:00 position value      U32 ro
// With the safety option (Config::srdo; CANopen Safety, EN 50325-5), the safety configuration a
// vendor's safety tool wrote, read-only here (writes abort 0x06010002):
//   0x1301:01..06 SRDO 1 parameters  direction 1 (transmit), refresh time (ms), SRVT 0, type 254,
//                                    COB-IDs 0xFF + 2n and 0x100 + 2n
//   0x1381:00..02 SRDO 1 mapping     2: 0x60040020 (position), 0x20040020 (its complement)
//   0x13FE:00 configuration valid    U8  0xA5 (0 with Misbehaviour::srdo_not_valid)
//   0x13FF:01 signature              U16 CRC-16 of those parameters (protocol/canopen_safety.hpp)
// Operational and valid, it sends SRDO 1 every refresh time (plant_sim/devices/srdo_producer.hpp),
// the position as the last set_position_counts gave it.
// Communication objects (0x1000-0x1FFF) return to these defaults on a reset communication.
// A SYNC of another length than 0x1019 gives is not a SYNC (no TPDO1): the device sends one
// EMCY 0x8240 (unexpected SYNC data length) and counts them, as CiA 301 stacks do.
#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/frame_ring.hpp"
#include "plant_sim/devices/srdo_producer.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/canopen.hpp"
#include "protocol/canopen_safety.hpp"

namespace exc::plant {

class Cia406Device {
 public:
  struct Misbehaviour {
    bool stay_pre_operational = false;  // ignores NMT start
    std::uint16_t abort_index = 0;      // aborts a download to this object (0: none) ...
    std::uint32_t abort_code = protocol::canopen::abort_code::kValueRange;  // ... with this code
    std::uint8_t pdo_length = 4;        // bytes of TPDO1 (4: as mapped)
    std::int64_t heartbeat_stops_us = -1;// sends no heartbeat from this time on (< 0: never)
    std::int64_t restart_us = -1;        // resets itself at this time (a boot-up follows; < 0: never)
    bool silent = false;                // never boots (no power, no bus)
    std::uint8_t saved_sync_overflow = 0;  // 0x1019 as an earlier user saved it (0x1010): restored on every reset
    bool srdo_not_valid = false;        // the safety tool never validated the configuration: 0x13FE = 0, no SRDO
    SrdoProducer::Misbehaviour srdo;    // how the SRDO itself misbehaves
  };
  struct Config {
    std::uint8_t node_id = 0;
    std::int64_t boot_time_us = 50000;  // from power-on or a reset to the boot-up
    Misbehaviour misbehave;
    bool srdo = false;                  // the safety option: SRDO 1 with the position
    std::uint16_t srdo_refresh_ms = 10; // its refresh time, as the safety tool configured it
  };

  explicit Cia406Device(const Config& c) noexcept;

  void power_on(std::int64_t t_us) noexcept;  // boots after boot_time_us
  // The plant's joint angle now, as the encoder's count (0 .. counts per rev - 1, wrapped).
  void set_position_counts(std::uint32_t counts) noexcept;
  void on_frame(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void tick(std::int64_t t_us) noexcept;  // boot-up and heartbeat when due
  // The next frame to send, in order; false when none waits.
  bool next_frame(protocol::Frame& out) noexcept { return queue_.pop(out); }

  protocol::canopen::NmtState nmt_state() const noexcept { return state_; }
  bool booted() const noexcept { return booted_; }
  std::uint32_t counts_per_rev() const noexcept { return counts_per_rev_; }
  std::uint32_t sync_window_us() const noexcept { return sync_window_us_; }
  std::uint16_t heartbeat_ms() const noexcept { return heartbeat_ms_; }
  std::uint8_t node_id() const noexcept { return cfg_.node_id; }
  bool tpdo_valid() const noexcept { return (tpdo_cob_ & 0x80000000u) == 0; }
  std::uint64_t syncs() const noexcept { return syncs_; }
  std::uint64_t emcy_sent() const noexcept { return emcy_; }
  std::uint64_t sync_length_errors() const noexcept { return sync_length_errors_; }
  std::uint64_t srdo_pairs() const noexcept { return srdo_.pairs(); }
  std::uint16_t srdo_signature() const noexcept { return srdo_signature_; }

 private:
  void reset_communication() noexcept;
  void boot(std::int64_t t_us) noexcept;
  void on_nmt(const protocol::Frame& f, std::int64_t t_us) noexcept;
  void on_sync(const protocol::Frame& f) noexcept;
  void on_sdo(const protocol::Frame& f) noexcept;
  // The download's answer: 0 when written, else the abort code.
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, unsigned bytes, std::uint32_t v) noexcept;
  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint32_t& v) const noexcept;
  std::uint32_t read_safety(std::uint16_t index, std::uint8_t sub, std::uint32_t& v) const noexcept;
  void enter(protocol::canopen::NmtState s, std::int64_t t_us) noexcept;  // the SRDO runs while operational
  void push(const protocol::Frame& f) noexcept { queue_.push(f); }  // a full queue drops, as a controller's would

  Config cfg_;
  protocol::canopen::NmtState state_ = protocol::canopen::NmtState::kBootUp;
  bool powered_ = false, booted_ = false;
  std::int64_t boot_at_us_ = 0, next_heartbeat_us_ = 0;
  std::uint32_t position_ = 0;
  // The object dictionary's writable entries.
  std::uint16_t operating_ = 0, heartbeat_ms_ = 0;
  std::uint32_t counts_per_rev_ = 1u << 13, total_range_ = 1u << 13;
  std::uint32_t sync_window_us_ = 0, tpdo_cob_ = 0, mapping_ = 0x60040020;
  std::uint8_t transmission_ = 1, mapped_ = 1, sync_overflow_ = 0;
  bool sync_length_error_ = false;  // its EMCY sent; again only after a reset
  std::uint64_t syncs_ = 0, emcy_ = 0, sync_length_errors_ = 0;
  protocol::canopen::SrdoConfig srdo_config_;
  std::uint16_t srdo_signature_ = 0;
  SrdoProducer srdo_;
  hal::FrameRing queue_{8};
};

}  // namespace exc::plant
