#pragma once
// Clocks, a periodic timer for the control loop and the real-time set-up of the process.
#include <cstdint>
#include <string>
#include <vector>

namespace exc::hal {

std::int64_t monotonic_ns() noexcept;  // CLOCK_MONOTONIC
std::int64_t realtime_ns() noexcept;   // CLOCK_REALTIME (the clock of Frame::timestamp_ns)

// Sleeps until the absolute CLOCK_MONOTONIC time (clock_nanosleep TIMER_ABSTIME; EINTR resumes).
void sleep_until_ns(std::int64_t abs_monotonic_ns) noexcept;

// Absolute-deadline periodic wake-ups on CLOCK_MONOTONIC: no drift, whatever the loop's work
// takes. Overruns as ros2_control's controller manager: when a deadline has already passed, the
// timer does not burst through the backlog; it skips every deadline that is already in the past
// (counted in Wake::missed) and sleeps to the next one still ahead, on the original grid.
class PeriodicTimer {
 public:
  struct Wake {
    std::int64_t deadline_ns;  // the deadline this wake-up serves (on the grid first + k * period)
    std::int64_t latency_ns;   // wake-up time minus deadline_ns (>= 0)
    std::uint32_t missed;      // deadlines skipped since the previous wake-up
  };

  // Throws std::invalid_argument for period_ns <= 0.
  explicit PeriodicTimer(std::int64_t period_ns);
  // The first wait() serves first_deadline_ns (e.g. monotonic_ns() + period).
  void start(std::int64_t first_deadline_ns) noexcept;
  // Sleeps until the next deadline (skipping those already past) and reports it.
  Wake wait() noexcept;

  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t next_deadline_ns() const noexcept { return next_ns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_ = 0;
};

struct RtConfig {
  bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  int fifo_priority = 0;    // 1..99: SCHED_FIFO at that priority; 0 = leave scheduling alone
  int cpu = -1;             // pin the calling thread to this CPU; -1 = no affinity
  long timer_slack_ns = 1;  // PR_SET_TIMERSLACK for the calling thread (0 = leave the 50 us default)
};

// Applies what it can and returns one warning line per setting that was not permitted, naming
// the setting and the errno text, e.g. "warning: SCHED_FIFO priority 80 not permitted (Operation
// not permitted): running with normal scheduling". Never fails for lack of privilege. Throws
// std::invalid_argument naming the value for a priority outside 0..99 or a CPU outside
// -1..(CPUs - 1). Scheduling and affinity apply to the calling thread.
std::vector<std::string> apply_realtime(const RtConfig& config);

}  // namespace exc::hal
