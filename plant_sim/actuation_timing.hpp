#pragma once
// How late the valves act, and which commands never arrive: the bus and ECU timing a run can
// impose on the plant node (scenario [timing], docs/robustness.md). A delay is drawn per command
// from a histogram of 0.1 ms bins (uniform within its bin), from the SYNC's instant; the valves
// act no earlier than the command before them (frames on one bus keep their order). A missed
// command is dropped before the valve driver sees it, as a frame the controller never sent. A
// valve bus slower than the loop takes only every Nth command; the valves hold it in between.
#include <array>
#include <cstddef>
#include <cstdint>

#include "plant_sim/random.hpp"

namespace exc::plant {

inline constexpr double kDelayBin = 1e-4;  // s
inline constexpr std::size_t kDelayBins = 21;  // 0 .. 2.1 ms

// The real-time bench's SYNC-to-actuation histogram on this project's 2-core machine: the sum of
// three runs of `excavator_bench --case 1 --controller proposed --mode realtime --duration 5`
// (2026-12-23, machine otherwise idle; 8691 commands), the plant's "per 0.1 ms" counts. Its last
// bin is "2 ms and more" on the bench, drawn here as 2.0-2.1 ms.
inline constexpr std::array<double, kDelayBins> kBenchActuationDelayCounts{
    39, 3273, 5258, 72, 20, 12, 4, 3, 1, 0, 4, 0, 0, 0, 0, 0, 0, 3, 0, 1, 1};

// The sampler's seed for a run's seed: its own stream, apart from the sensors' noise.
constexpr std::uint64_t timing_seed(std::uint64_t run_seed) noexcept { return run_seed ^ 0x74696d696e67ull; }

struct ActuationTiming {
  std::array<double, kDelayBins> delay_weights{};  // all 0: no added delay
  double missed_command_probability = 0.0;
  // The valves take the command of SYNC 1, N + 1, 2N + 1, ... and hold it for N periods (as a
  // J1939 driver on a 500 kbit/s bus takes one every 5th period, docs/robustness.md). The
  // driver still checks every command; the controller does not know which ones act.
  std::uint32_t valve_update_every_periods = 1;
  std::uint64_t seed = 1;

  // Whether the valves act on the command that answers the plant's sync_number-th SYNC (from 1).
  bool valves_take(std::uint64_t sync_number) const noexcept {
    return valve_update_every_periods <= 1 || sync_number % valve_update_every_periods == 1;
  }
  bool active() const noexcept {
    if (missed_command_probability > 0.0 || valve_update_every_periods > 1) return true;
    for (double w : delay_weights)
      if (w > 0.0) return true;
    return false;
  }
};

class ActuationTimingSampler {
 public:
  explicit ActuationTimingSampler(const ActuationTiming& t) noexcept : t_(t), rng_(t.seed) {
    for (double w : t.delay_weights) total_ += w;
  }
  // A delay (s) drawn from the histogram; 0 when it is empty. Cost: one pass over the bins.
  double delay() noexcept {
    if (!(total_ > 0.0)) return 0.0;
    double u = rng_.uniform() * total_;
    std::size_t bin = 0;
    while (bin + 1 < kDelayBins && u >= t_.delay_weights[bin]) u -= t_.delay_weights[bin++];
    return kDelayBin * (static_cast<double>(bin) + rng_.uniform());
  }
  bool missed() noexcept {
    return t_.missed_command_probability > 0.0 && rng_.uniform() < t_.missed_command_probability;
  }

 private:
  ActuationTiming t_;
  Random rng_;
  double total_ = 0.0;
};

}  // namespace exc::plant
