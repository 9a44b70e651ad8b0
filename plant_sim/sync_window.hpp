#pragma once
// The plant's real-time answers: a SYNC is answered only within its window after it was received,
// as CiA 301's synchronous window (object 1007h) discards a synchronous TPDO past its end. A node
// that stalled longer answers the SYNCs that came after, never the backlog it queued: a valve
// status 128 periods late carries the same 7-bit SyncCycle as the current period's (the
// encoders' echo has 15 bits). The window (kSyncWindowPeriods) is far inside those 128 periods
// and far above the host's stalls of a few ms, whose late answers the controller counts as late.
#include <cstdint>

namespace exc::plant {

inline constexpr int kSyncWindowPeriods = 16;

class SyncWindow {
 public:
  explicit SyncWindow(std::int64_t length_ns) noexcept : length_ns_(length_ns) {}

  // rx_ns: the SYNC's receive time (0: not known, taken as now); now_ns on the same clock.
  // O(1), no I/O. Counts what it refuses.
  bool admits(std::int64_t rx_ns, std::int64_t now_ns) noexcept {
    const bool in = rx_ns == 0 || now_ns - rx_ns <= length_ns_;
    if (!in) ++outside_;
    return in;
  }
  std::uint64_t outside() const noexcept { return outside_; }  // SYNCs left unanswered
  std::int64_t length_ns() const noexcept { return length_ns_; }

 private:
  std::int64_t length_ns_;
  std::uint64_t outside_ = 0;
};

}  // namespace exc::plant
