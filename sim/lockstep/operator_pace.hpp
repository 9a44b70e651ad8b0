#pragma once
// Lockstep on the bus keeps the operator inside simulated time.
//
// In lockstep the controller and the plant run as fast as they answer each other (several
// times real time); the operator (the bench, or excavator_operator) is a third process that
// sends its heartbeat by what it sees, and keeps up only while the host schedules it. A host
// stall of a few tens of milliseconds would then be hundreds of controller periods without a
// heartbeat: an operator_heartbeat fault that no machine, where the operator lives in wall
// time, would have. So the plant holds its answer to a SYNC while the operator, once heard,
// has been silent for more than `max_silence` plant periods (half the controller's heartbeat
// timeout: the controller then never sees a silence it would fault on), up to a wall-clock
// limit the shell applies. A hold that ends without the operator is given up: the plant goes
// on, and holds again only once the operator is heard again (so an operator that really
// stopped still faults the controller, a wall-clock limit later).
//
// Pure bookkeeping, O(1) per call; the shell reads the frames and waits.
#include <cstdint>

namespace exc {

class OperatorPace {
 public:
  // max_silence: plant periods without an OPERATOR_CMD after which the plant holds; 0: never.
  explicit OperatorPace(std::uint64_t max_silence) noexcept : max_silence_(max_silence) {}

  // An OPERATOR_CMD arrived while the plant was at SYNC `cycle` (its cycle count).
  void heard(std::uint64_t cycle) noexcept {
    heard_ = true;
    last_heard_ = cycle;
    ++frames_;
  }
  // Whether the answer to SYNC `cycle` waits for the operator.
  [[nodiscard]] bool must_hold(std::uint64_t cycle) const noexcept {
    return max_silence_ != 0 && heard_ && cycle > last_heard_ + max_silence_;
  }
  // A hold that ended with the operator heard (`waited_s` of wall time).
  void held(double waited_s) noexcept {
    ++holds_;
    if (waited_s > longest_hold_s_) longest_hold_s_ = waited_s;
  }
  // A hold that reached the wall-clock limit: no more holds until the operator is heard again.
  void gave_up() noexcept {
    ++given_up_;
    heard_ = false;
  }

  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }
  [[nodiscard]] std::uint64_t holds() const noexcept { return holds_; }
  [[nodiscard]] std::uint64_t given_up() const noexcept { return given_up_; }
  [[nodiscard]] double longest_hold_s() const noexcept { return longest_hold_s_; }
  [[nodiscard]] std::uint64_t max_silence() const noexcept { return max_silence_; }

 private:
  std::uint64_t max_silence_;
  bool heard_ = false;
  std::uint64_t last_heard_ = 0;
  std::uint64_t frames_ = 0, holds_ = 0, given_up_ = 0;
  double longest_hold_s_ = 0;
};

}  // namespace exc
