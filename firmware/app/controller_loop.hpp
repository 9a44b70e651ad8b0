#pragma once
// The controller's loop shell: paces the ControllerNode on a CAN port.
//   real time: absolute 1 kHz deadlines (clock_nanosleep, missed periods skipped and counted);
//              SYNC at the deadline, then the answers as soon as all are in (waiting on the
//              port at most until `sample_offset` after the deadline), then compute/send.
//   lockstep:  no clock: SYNC, then block until every sensor answer is in, then compute/send,
//              so the plant is paced by the handshake and a run is deterministic.
// Everything is allocated before the first period; the loop allocates nothing.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "hal/can_port.hpp"
#include "firmware/app/node_telemetry.hpp"
#include "firmware/node/controller_node.hpp"

namespace exc {

enum class TimingMode : std::uint8_t { kRealTime, kLockstep };

struct LoopConfig {
  TimingMode mode = TimingMode::kRealTime;
  std::uint64_t cycles = 0;          // periods to run; 0 = until stopped
  double sample_offset = 600e-6;     // s, real time: the longest wait for the answers after SYNC
  // s, real time: the timer wakes this much before each deadline and the loop reads the clock
  // until the deadline, so the SYNC (the machine's sampling instant) does not carry the
  // scheduler's wake-up latency. Costs that share of one CPU.
  double spin = 0.0;
  double lockstep_timeout = 5.0;     // s, lockstep: longest wait for the answers (or the arm request)
  bool wait_for_arm = true;          // lockstep: first SYNC only after the operator's arm request
  // Lockstep: this many runs of `cycles` periods, each begun by an arm request (a sequence of
  // jobs, one controller process). Between runs no period runs and the receive E2E state is
  // forgotten (ControllerNode::forget_senders): the bench starts a fresh plant for each run.
  std::uint32_t runs = 1;
  std::vector<ControllerTelemetry>* telemetry = nullptr;  // reserved by the caller, or none
};

// Fixed-size histogram (no heap): 0.1 us bins up to 1 ms, one overflow bin (its quantile is the max).
// Two tiers, fixed size: 0.1 us bins below 1 ms (a real-time period's execution and wake-up
// latency), 10 us bins from 1 ms to 100 ms (lockstep handshakes, stalls, emulation); beyond
// that one overflow bin, reported by the maximum.
class LatencyHistogram {
 public:
  static constexpr std::size_t kFineBins = 10000;
  static constexpr double kFineWidth = 1e-7;  // s
  static constexpr std::size_t kCoarseBins = 9900;
  static constexpr double kCoarseWidth = 1e-5;  // s, from kFineBins * kFineWidth = 1 ms
  void add(double seconds) noexcept;
  // s: the upper edge of the bin holding the quantile (never above the maximum seen).
  double quantile(double q) const noexcept;
  double max() const noexcept { return max_; }
  std::uint64_t count() const noexcept { return n_; }
  // Samples below `seconds`, to the bins' resolution (a multiple of the bin width is exact).
  std::uint64_t count_below(double seconds) const noexcept;

 private:
  static constexpr std::size_t kBins = kFineBins + kCoarseBins;  // + 1 overflow
  std::array<std::uint32_t, kBins + 1> bins_{};
  std::uint64_t n_ = 0;
  double max_ = 0;
};

struct LoopResult {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;          // real time: deadlines missed (skipped)
  std::uint64_t tx_failures = 0;       // frames the port refused (overrun or error)
  LatencyHistogram exec_time;          // s, per period: SYNC send + read/compute/send
  LatencyHistogram wake_latency;       // s, real time only
  std::uint64_t telemetry_dropped = 0; // telemetry records beyond the reserved capacity
  bool stopped = false;                // ended by the stop flag
  std::string error;                   // lockstep: why the loop gave up (empty = fine)
};

LoopResult run_controller_loop(ControllerNode& node, hal::CanPort& port, const LoopConfig& cfg,
                               const std::atomic<bool>& stop) noexcept;

}  // namespace exc
