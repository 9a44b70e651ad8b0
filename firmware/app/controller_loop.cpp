#include "firmware/app/controller_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <span>

#include "hal/rt_clock.hpp"

namespace exc {

void LatencyHistogram::add(double seconds) noexcept {
  if (!(seconds >= 0.0)) seconds = 0.0;
  constexpr double fine_top = static_cast<double>(kFineBins) * kFineWidth;
  std::size_t i = kBins;  // overflow
  if (seconds < fine_top) {
    i = std::min(static_cast<std::size_t>(seconds / kFineWidth), kFineBins - 1);
  } else {
    const double c = (seconds - fine_top) / kCoarseWidth;
    if (c < static_cast<double>(kCoarseBins)) i = kFineBins + static_cast<std::size_t>(c);
  }
  ++bins_[i];
  ++n_;
  max_ = std::max(max_, seconds);
}

double LatencyHistogram::quantile(double q) const noexcept {
  if (n_ == 0) return 0.0;
  const auto target = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n_))));
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    acc += bins_[i];
    if (acc >= target) {
      const double edge = i < kFineBins ? static_cast<double>(i + 1) * kFineWidth
                                        : static_cast<double>(kFineBins) * kFineWidth +
                                              static_cast<double>(i - kFineBins + 1) * kCoarseWidth;
      return std::min(edge, max_);
    }
  }
  return max_;
}

std::uint64_t LatencyHistogram::count_below(double seconds) const noexcept {
  constexpr double fine_top = static_cast<double>(kFineBins) * kFineWidth;
  std::size_t end = kBins;  // bins wholly below `seconds`
  if (seconds < fine_top) {
    end = static_cast<std::size_t>(std::max(0.0, std::round(seconds / kFineWidth)));
  } else {
    end = kFineBins + std::min(kCoarseBins, static_cast<std::size_t>(std::round((seconds - fine_top) / kCoarseWidth)));
  }
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < end; ++i) acc += bins_[i];
  return acc;
}

namespace {

double s_of(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

void send_all(hal::CanPort& port, const ControllerNode::Outgoing& out, LoopResult& r) noexcept {
  r.tx_failures += port.send_batch(std::span(out.frames.data(), out.count));
}

void record(const ControllerNode& node, const LoopConfig& cfg, LoopResult& r) noexcept {
  if (!cfg.telemetry) return;
  if (cfg.telemetry->size() < cfg.telemetry->capacity())
    cfg.telemetry->push_back(node_telemetry(node));  // within the reserved capacity: no heap
  else
    ++r.telemetry_dropped;
}

void run_realtime(ControllerNode& node, hal::CanPort& port, const LoopConfig& cfg, const std::atomic<bool>& stop,
                  LoopResult& r) noexcept {
  const auto period_ns = static_cast<std::int64_t>(std::llround(node.period() * 1e9));
  const auto offset_ns = static_cast<std::int64_t>(std::llround(cfg.sample_offset * 1e9));
  const auto spin_ns = static_cast<std::int64_t>(std::llround(cfg.spin * 1e9));
  hal::PeriodicTimer timer(period_ns);  // wakes `spin` early; the rest of the way on the clock
  const std::int64_t first_deadline = hal::monotonic_ns() + period_ns;
  timer.start(first_deadline - spin_ns);
  LoopTiming timing;
  protocol::Frame f;
  while (!stop.load(std::memory_order_relaxed) && (cfg.cycles == 0 || r.cycles < cfg.cycles)) {
    hal::PeriodicTimer::Wake w = timer.wait();
    w.deadline_ns += spin_ns;
    std::int64_t t0 = hal::monotonic_ns();
    while (t0 < w.deadline_ns) t0 = hal::monotonic_ns();
    w.latency_ns = t0 - w.deadline_ns;
    r.overruns += w.missed;
    const auto index = static_cast<std::uint32_t>((w.deadline_ns - first_deadline) / period_ns);
    // Answers that came after the last period's window are taken now, before the SYNC: their
    // values are the newest there are, but they do not count as this period's answers.
    while (port.receive(f)) node.on_frame(f);
    for (const protocol::Frame& s : node.begin_cycle(index))
      if (port.send(s) != hal::SendResult::kOk) ++r.tx_failures;
    const std::int64_t t1 = hal::monotonic_ns();
    // The answers are read as soon as they are all in, or at the end of the sample window.
    const std::int64_t window_end = w.deadline_ns + offset_ns;
    while (port.receive(f)) node.on_frame(f);
    for (std::int64_t now = hal::monotonic_ns(); !node.answers_in() && now < window_end;
         now = hal::monotonic_ns()) {
      if (port.wait_readable(std::chrono::nanoseconds(window_end - now)))
        while (port.receive(f)) node.on_frame(f);
    }
    const std::int64_t t2 = hal::monotonic_ns();
    timing.wake_latency_s = s_of(w.latency_ns);
    timing.overruns = r.overruns;
    send_all(port, node.end_cycle(timing), r);
    record(node, cfg, r);
    const double exec = s_of((t1 - t0) + (hal::monotonic_ns() - t2));
    r.exec_time.add(exec);
    r.wake_latency.add(s_of(w.latency_ns));
    timing.exec_time_s = exec;
    timing.max_exec_time_s = r.exec_time.max();
    ++r.cycles;
  }
}

void run_lockstep(ControllerNode& node, hal::CanPort& port, const LoopConfig& cfg, const std::atomic<bool>& stop,
                  LoopResult& r) noexcept {
  const auto timeout = std::chrono::nanoseconds(static_cast<std::int64_t>(cfg.lockstep_timeout * 1e9));
  protocol::Frame f;
  auto wait_until = [&](auto done) {
    const std::int64_t give_up = hal::monotonic_ns() + timeout.count();
    while (!done()) {
      if (stop.load(std::memory_order_relaxed)) return false;
      const std::int64_t left = give_up - hal::monotonic_ns();
      if (left <= 0) return false;
      if (port.wait_readable(std::chrono::nanoseconds(std::min<std::int64_t>(left, 100'000'000))))
        while (port.receive(f)) node.on_frame(f);
    }
    return true;
  };
  // Before the arm no period runs; jobs sent meanwhile are still checked and answered.
  auto wait_for_arm = [&](std::uint32_t run) {
    if (wait_until([&] {
          while (node.jobs_pending()) send_all(port, node.service_jobs(), r);
          return node.arm_requested();
        }))
      return true;
    if (!stop)
      r.error = "no arm request from the operator within the lockstep timeout" +
                (run == 0 ? std::string() : " (before run " + std::to_string(run + 1) + ")");
    return false;
  };
  if (cfg.wait_for_arm && !wait_for_arm(0)) return;
  std::array<protocol::Frame, ControllerNode::kMaxOut + 2> batch{};  // a period's frames + the next SYNCs
  bool sync_sent = false;  // this period's SYNC went out with the last period's frames
  const std::uint32_t runs = std::max<std::uint32_t>(1, cfg.runs);
  for (std::uint32_t run = 0; !stop.load(std::memory_order_relaxed) && (cfg.cycles == 0 || r.cycles < cfg.cycles * runs);) {
    if (cfg.cycles != 0 && r.cycles == cfg.cycles * (run + 1)) {  // the next run: a fresh plant, the next arm
      ++run;
      node.forget_senders();
      if (!wait_for_arm(run)) return;
    }
    const std::int64_t t0 = hal::monotonic_ns();
    if (!sync_sent)
      for (const protocol::Frame& s : node.begin_cycle())
        if (port.send(s) != hal::SendResult::kOk) ++r.tx_failures;
    if (!wait_until([&] { return node.answers_in(); })) {
      if (!stop) r.error = "no complete sensor answer within the lockstep timeout at cycle " + std::to_string(r.cycles);
      return;
    }
    while (port.receive(f)) node.on_frame(f);
    // No timing fields: the frames depend on the input only. Within a run the next SYNC goes in
    // the same batch (one datagram on the UDP bus): nothing is received between the two anyway.
    const ControllerNode::Outgoing& out = node.end_cycle();
    std::copy_n(out.frames.begin(), out.count, batch.begin());
    std::size_t n = out.count;
    record(node, cfg, r);
    ++r.cycles;
    const bool run_goes_on = cfg.cycles == 0 || r.cycles % cfg.cycles != 0;
    sync_sent = run_goes_on && !stop.load(std::memory_order_relaxed);
    if (sync_sent)
      for (const protocol::Frame& s : node.begin_cycle()) batch[n++] = s;
    r.tx_failures += port.send_batch(std::span(batch.data(), n));
    r.exec_time.add(s_of(hal::monotonic_ns() - t0));
  }
}

}  // namespace

LoopResult run_controller_loop(ControllerNode& node, hal::CanPort& port, const LoopConfig& cfg,
                               const std::atomic<bool>& stop) noexcept {
  LoopResult r;
  if (cfg.mode == TimingMode::kRealTime)
    run_realtime(node, port, cfg, stop, r);
  else
    run_lockstep(node, port, cfg, stop, r);
  r.stopped = stop.load();
  return r;
}

}  // namespace exc
