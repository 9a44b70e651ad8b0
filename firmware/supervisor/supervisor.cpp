#include "supervisor.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace exc {

const char* fault_name(Fault f) noexcept {
  switch (f) {
    case Fault::kEncBoomTimeout: return "enc_boom_timeout";
    case Fault::kEncArmTimeout: return "enc_arm_timeout";
    case Fault::kEncBucketTimeout: return "enc_bucket_timeout";
    case Fault::kValveStatusTimeout: return "valve_status_timeout";
    case Fault::kE2eErrors: return "e2e_errors";
    case Fault::kValveDriverFault: return "valve_driver_fault";
    case Fault::kBusOff: return "bus_off";
    case Fault::kErrorPassive: return "error_passive";
    case Fault::kLoopOverruns: return "loop_overruns";
    case Fault::kJointLimit: return "joint_limit";
    case Fault::kTipWorkspace: return "tip_workspace";
    case Fault::kJointSpeed: return "joint_speed";
    case Fault::kNonFinite: return "non_finite";
    case Fault::kSingularJacobian: return "singular_jacobian";
    case Fault::kBarrierCrossed: return "barrier_crossed";
    case Fault::kCount: break;
  }
  return "?";
}

std::uint64_t Supervisor::Window::add(std::uint32_t v) noexcept {
  sum -= ring[head];
  ring[head] = v;
  sum += v;
  head = (head + 1) % size;
  return sum;
}

Supervisor::Supervisor(const SupervisorConfig& cfg) noexcept : cfg_(cfg) {
  cfg_.input_timeout_periods = std::max(1, cfg_.input_timeout_periods);
  e2e_.size = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(1, cfg.e2e_window_periods)), 1, kMaxWindow);
  overruns_.size =
      std::clamp<std::size_t>(static_cast<std::size_t>(std::max(1, cfg.overrun_window_periods)), 1, kMaxWindow);
}

void Supervisor::latch(std::uint16_t faults, std::uint32_t cycle) noexcept {
  if (!faults) return;
  for (std::size_t i = 0; i < kFaultCount; ++i)
    if (faults & (1u << i)) ++counters_.detected[i];
  if (mode_ != SupervisorMode::kSafe) {
    ++counters_.safe_entries;
    mode_ = SupervisorMode::kSafe;
    first_fault_ = static_cast<std::uint8_t>(std::countr_zero(static_cast<unsigned>(faults)) + 1);
    fault_cycle_ = cycle;
  }
  latched_ |= faults;
}

std::uint16_t Supervisor::check_inputs(const SupervisorInputs& in, std::uint32_t cycle) noexcept {
  active_ = 0;
  std::uint16_t found = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    gap_[i] = (in.fresh & (1u << i)) ? 0 : gap_[i] + 1;
    counters_.longest_gap[i] = std::max(counters_.longest_gap[i], gap_[i]);
    if (gap_[i] >= static_cast<std::uint32_t>(cfg_.input_timeout_periods))
      found |= fault_bit(static_cast<Fault>(static_cast<std::uint8_t>(Fault::kEncBoomTimeout) + i));
  }
  const auto e2e = static_cast<std::uint32_t>(std::min<std::uint64_t>(e2e_.add(in.rejected), UINT32_MAX));
  counters_.e2e_window_peak = std::max(counters_.e2e_window_peak, e2e);
  if (e2e > static_cast<std::uint32_t>(cfg_.e2e_max_errors)) found |= fault_bit(Fault::kE2eErrors);
  const auto missed = static_cast<std::uint32_t>(std::min<std::uint64_t>(in.missed_periods, UINT32_MAX));
  const auto over = static_cast<std::uint32_t>(std::min<std::uint64_t>(overruns_.add(missed), UINT32_MAX));
  counters_.overrun_window_peak = std::max(counters_.overrun_window_peak, over);
  if (over > static_cast<std::uint32_t>(cfg_.overrun_max_periods)) found |= fault_bit(Fault::kLoopOverruns);
  // The driver's watchdog flag (bit 0) stays set until our first command has reached it: expected
  // until a status without it has come (after a restart of either node, too).
  if ((in.fresh & 0x08) && !(in.valve_faults & 1u)) driver_commanded_ = true;
  const unsigned valve = (in.fresh & 0x08) ? (driver_commanded_ ? in.valve_faults : in.valve_faults & ~1u) : 0u;
  if (valve) found |= fault_bit(Fault::kValveDriverFault);
  if (in.bus_off) found |= fault_bit(Fault::kBusOff);
  if (in.error_passive) found |= fault_bit(Fault::kErrorPassive);

  if (mode_ == SupervisorMode::kInit) {
    // Nothing is monitored before every input has been heard once with a healthy valve driver;
    // the counts start then. Its watchdog flag (bit 0) is expected here: it stays set until our
    // first command has reached it.
    if (in.fresh == 0x0F && (in.valve_faults & ~1u) == 0) {
      mode_ = SupervisorMode::kReady;
      gap_.fill(0);
    }
    return 0;
  }
  active_ = found;
  latch(found, cycle);
  return found;
}

std::uint16_t Supervisor::envelope_faults(const Vec3& q, const Vec3& tip) const noexcept {
  std::uint16_t f = 0;
  for (int i = 0; i < 3; ++i)
    if (!(q[i] >= cfg_.joint_lower[i] && q[i] <= cfg_.joint_upper[i])) f |= fault_bit(Fault::kJointLimit);
  if (!(tip[0] >= cfg_.tip_box_x[0] && tip[0] <= cfg_.tip_box_x[1] && tip[1] >= cfg_.tip_box_y[0] &&
        tip[1] <= cfg_.tip_box_y[1]))
    f |= fault_bit(Fault::kTipWorkspace);
  return f;
}

std::uint16_t Supervisor::check_outputs(const SupervisorOutputs& out, std::uint32_t cycle) noexcept {
  if (mode_ != SupervisorMode::kArmed) return 0;
  std::uint16_t found = envelope_faults(out.q, out.tip);
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(out.qd[i]) <= cfg_.joint_speed_limit[i])) found |= fault_bit(Fault::kJointSpeed);
  if (out.non_finite) found |= fault_bit(Fault::kNonFinite);
  if (out.singular) found |= fault_bit(Fault::kSingularJacobian);
  for (int i = 0; i < 3; ++i)
    if (cfg_.barrier_channel[static_cast<std::size_t>(i)] && !(std::abs(out.eps[i]) < out.bound[i]))
      found |= fault_bit(Fault::kBarrierCrossed);
  active_ |= found;
  latch(found, cycle);
  return found;
}

ArmRefusal Supervisor::arm(const SupervisorInputs& in, bool start_ok, const Vec3& q, const Vec3& tip) noexcept {
  if (mode_ == SupervisorMode::kArmed || mode_ == SupervisorMode::kInit) return ArmRefusal::kNotReady;
  if (in.fresh != 0x0F) return ArmRefusal::kInputsIncomplete;
  if (active_ || envelope_faults(q, tip)) return ArmRefusal::kFaultActive;
  if (!start_ok) return ArmRefusal::kBadStart;
  if (mode_ == SupervisorMode::kSafe) {
    ++counters_.rearms;
    latched_ = 0;
    first_fault_ = 0;
    fault_cycle_ = 0;
  }
  ++counters_.arms;
  mode_ = SupervisorMode::kArmed;
  return ArmRefusal::kNone;
}

void Supervisor::disarm() noexcept {
  if (mode_ != SupervisorMode::kArmed) return;
  ++counters_.disarms;
  mode_ = SupervisorMode::kReady;
}

}  // namespace exc
