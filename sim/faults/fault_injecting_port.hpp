#pragma once
// A CAN port with a fault injector on it (bench only): a hal::CanPort decorator, so a node runs
// unchanged on it. The rules apply to the frames the node sends (before they reach the bus) and
// to the frames it receives (before it takes them), by identifier; one injector holds both, so
// its counters are per rule. Frames held (delayed, waiting to be reordered) and flood frames go
// out on the next send, receive or wait_readable call at or after their due time; with a clock
// that advances by itself (FaultClock::wall) wait_readable also wakes for them.
// No allocation after construction; stats() and name() are the wrapped port's (what went over
// the medium); the injector's own counts are in injector() and counters().
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "hal/can_port.hpp"
#include "sim/faults/fault_injector.hpp"

namespace exc::faults {

// The injector's time, ns: a function and its context, so the in-process runner can give
// simulated time and the plant program its own clock.
struct FaultClock {
  using Fn = std::int64_t (*)(const void* context) noexcept;
  Fn now = nullptr;
  const void* context = nullptr;
  bool wall = false;  // true: advances while the port waits (a real clock)
  std::int64_t operator()() const noexcept { return now(context); }
  // Simulated time the caller advances: reads *ns at every call.
  static FaultClock reading(const std::int64_t* ns) noexcept {
    return {[](const void* c) noexcept { return *static_cast<const std::int64_t*>(c); }, ns, false};
  }
};

class FaultInjectingPort final : public hal::CanPort {
 public:
  static constexpr std::uint8_t kSent = 0, kReceived = 1;  // the injector's channels
  static constexpr std::size_t kRxQueueCapacity = 1024;    // received frames the injector passed on, not yet taken

  struct Counters {
    std::uint64_t tx_failures = 0;     // released or inserted frames the wrapped port refused
    std::uint64_t rx_queue_drops = 0;  // frames for the node lost because the queue was full
  };

  // Throws std::invalid_argument for an invalid rule (FaultInjector).
  FaultInjectingPort(hal::CanPort& inner, const std::vector<FaultRule>& rules, std::uint64_t seed, FaultClock clock);

  // The frame goes through the rules; the result is the worst of the wrapped port's answers for
  // what went out now (kOk when it was held or dropped: the sender cannot tell).
  hal::SendResult send(const protocol::Frame& frame) noexcept override;
  // send_batch is CanPort's: one send per frame, so each rule sees every frame.
  bool receive(protocol::Frame& out) noexcept override;
  bool wait_readable(std::chrono::nanoseconds timeout) noexcept override;
  const hal::PortStats& stats() const noexcept override { return inner_.stats(); }
  const std::string& name() const noexcept override { return inner_.name(); }

  const FaultInjector& injector() const noexcept { return injector_; }
  const Counters& counters() const noexcept { return counters_; }
  // The injector's JSON object with the port's counters added ("tx_failures", "rx_queue_drops").
  nlohmann::ordered_json json() const;

 private:
  void service(std::int64_t now) noexcept;
  hal::SendResult dispatch() noexcept;

  hal::CanPort& inner_;
  FaultInjector injector_;
  FaultClock clock_;
  FaultOutput out_;
  std::vector<protocol::Frame> rx_;  // a ring of kRxQueueCapacity
  std::size_t rx_head_ = 0, rx_count_ = 0;
  std::uint64_t refused_ = 0;  // sends the wrapped port refused in the last dispatch
  Counters counters_;
};

}  // namespace exc::faults
