#include "controller_node.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace exc {

namespace {

std::array<double, 3> arr(const Vec3& v) noexcept { return {v[0], v[1], v[2]}; }

// The DBC and the machine file describe the same sensors; a mismatch would scale every
// measurement wrongly, so it stops start-up.
void check_scaling(const protocol::Dbc& dbc, const char* msg, const char* sig, double expected, const char* what) {
  const protocol::MessageDef* m = dbc.find(msg);
  const protocol::SignalDef* s = m ? m->find(sig) : nullptr;
  if (!s) throw std::invalid_argument(std::string("DBC has no signal ") + msg + "." + sig);
  if (std::abs(s->factor - expected) > 1e-12 * std::abs(expected))
    throw std::invalid_argument(std::string("DBC ") + msg + "." + sig + " factor " + std::to_string(s->factor) +
                                " disagrees with the machine file's " + what + " (" + std::to_string(expected) + ")");
}

}  // namespace

ControllerKind controller_kind_from_name(std::string_view name) noexcept {
  if (name == "proposed") return ControllerKind::kProposed;
  if (name == "smoc") return ControllerKind::kSmoc;
  if (name == "esoc") return ControllerKind::kEsoc;
  if (name == "joint_pd") return ControllerKind::kJointPd;
  return ControllerKind::kNone;
}

const char* controller_kind_name(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::kProposed: return "proposed";
    case ControllerKind::kSmoc: return "smoc";
    case ControllerKind::kEsoc: return "esoc";
    case ControllerKind::kJointPd: return "joint_pd";
    case ControllerKind::kNone: break;
  }
  return "none";
}

ControllerNode::ControllerNode(const MachineParams& machine, const protocol::Dbc& dbc, const Scenario& scenario,
                               double period, const protocol::E2eConfig& e2e)
    : machine_(machine),
      scenario_(scenario),
      period_(period),
      codec_(dbc, e2e),
      model_(machine),
      difference_(period, scenario.velocity_filter),
      smo_(model_, table2_smo_config(), period),
      eso_(model_, table2_eso_config(), period),
      joint_pd_(model_, scenario.pd,
                JointReference(scenario.q_initial, scenario.q_target, scenario.move_start, scenario.move_time)) {
  if (!(period > 0.0) || !std::isfinite(period)) throw std::invalid_argument("controller period must be positive");
  for (const char* enc : {"ENC_BOOM", "ENC_ARM", "ENC_BUCKET"})
    check_scaling(dbc, enc, "Position", machine.sensors.encoder_resolution(), "sensors.encoder_bits");
  for (const char* sig : {"PressureCap1", "PressureRod1", "PressureCap2", "PressureRod2", "PressureCap3", "PressureRod3"})
    check_scaling(dbc, "VALVE_STATUS", sig, machine.sensors.pressure_resolution(),
                  "sensors.pressure_range_MPa / pressure_bits");
  cycle_cfg_.period = period;
  cycle_cfg_.force_loop = scenario.force_loop;
  cycle_cfg_.observer_input = scenario.observer_input;
  configured_kind_ = controller_kind_from_name(scenario.controller);
  if (configured_kind_ == ControllerKind::kNone)
    throw std::invalid_argument("scenario controller '" + scenario.controller + "' unknown");
  if (!select(configured_kind_))
    throw std::invalid_argument("scenario controller '" + scenario.controller + "' cannot run this reference");
  meas_.q = scenario.q_initial;
  meas_.p_cap.setZero();
  meas_.p_rod.setZero();
  last_out_.spool.setZero();
  last_out_.qd_hat.setZero();
  last_out_.d_hat.setZero();
  last_out_.force_desired.setZero();
  last_out_.force_measured.setZero();
}

// Builds the chosen observer/controller pair in place (no heap: optional storage).
bool ControllerNode::select(ControllerKind kind) noexcept {
  Observer* observer = &difference_;
  Controller* controller = &joint_pd_;
  if (kind == ControllerKind::kJointPd) {
    if (scenario_.follows_contour()) return false;
  } else {
    if (!scenario_.follows_contour()) return false;
    const ContouringPreset preset = kind == ControllerKind::kProposed ? ContouringPreset::kProposed
                                    : kind == ControllerKind::kSmoc   ? ContouringPreset::kSmoc
                                                                      : ContouringPreset::kEsoc;
    ContouringConfig cfg = table2_contouring_config(preset, scenario_.bounds, scenario_.barrier_weight);
    cfg.barrier_clamp_fraction = scenario_.barrier_clamp_fraction;
    cfg.frame = scenario_.task_frame;
    contouring_.emplace(model_, scenario_.contour, cfg);
    controller = &*contouring_;
    observer = preset_observer(preset) == ObserverKind::kSlidingMode ? static_cast<Observer*>(&smo_) : &eso_;
  }
  cycle_run_.emplace(machine_, cycle_cfg_, *observer, *controller);
  kind_ = kind;
  return true;
}

const protocol::Frame& ControllerNode::begin_cycle(std::uint32_t index) noexcept {
  fresh_ = 0;
  cycle_ = index;
  protocol::SyncMsg s;
  s.cycle = cycle_;
  if (!codec_.encode(s, sync_frame_)) ++counters_.encode_failures;
  return sync_frame_;
}

void ControllerNode::count_reject(protocol::Reject r) noexcept {
  ++counters_.rejected[static_cast<std::size_t>(r)];
  ++counters_.rejected_total;
}

void ControllerNode::on_frame(const protocol::Frame& f) noexcept {
  ++counters_.frames_in;
  if (f.error()) {  // bus error frames: reported by the port's counters, never decoded as data
    ++counters_.error_frames;
    return;
  }
  protocol::Decoded d;
  const protocol::Reject r = codec_.decode(f, d);
  if (r != protocol::Reject::kNone) {
    count_reject(r);
    return;
  }
  switch (d.kind) {
    case protocol::MessageKind::kEncBoom:
    case protocol::MessageKind::kEncArm:
    case protocol::MessageKind::kEncBucket: {
      const int j = d.joint();
      if (d.enc.status & 1u) break;  // the encoder reports its own fault: keep the last value
      meas_.q[j] = d.enc.position_rad;
      fresh_ |= static_cast<std::uint8_t>(1u << j);
      break;
    }
    case protocol::MessageKind::kValveStatus:
      for (int i = 0; i < 3; ++i) {
        meas_.p_cap[i] = d.valve_status.p_cap_pa[static_cast<std::size_t>(i)];
        meas_.p_rod[i] = d.valve_status.p_rod_pa[static_cast<std::size_t>(i)];
      }
      fresh_ |= 0x08;
      break;
    case protocol::MessageKind::kOperatorCmd:
      handle_request(d.op);
      break;
    default:
      ++counters_.unexpected;
      break;
  }
}

void ControllerNode::handle_request(const protocol::OperatorCmdMsg& op) noexcept {
  last_refusal_ = RequestRefusal::kNone;
  auto refuse = [&](RequestRefusal why) {
    last_refusal_ = why;
    ++counters_.refused_requests;
  };
  if (op.request == 2) {  // disarm: always honoured
    if (mode_ == NodeMode::kArmed) ++counters_.disarms;
    mode_ = NodeMode::kReady;
    arm_pending_ = false;
    return;
  }
  if (op.request != 1) return;
  if (mode_ != NodeMode::kReady) return refuse(RequestRefusal::kNotReady);
  if (op.contour_select > 1) return refuse(RequestRefusal::kUnknownContour);
  const ControllerKind want =
      op.controller_select == 0 ? configured_kind_ : static_cast<ControllerKind>(op.controller_select);
  if (want != kind_ && !select(want)) return refuse(RequestRefusal::kUnknownController);
  arm_pending_ = true;  // armed at the next end_cycle, from that period's measurement
}

const ControllerNode::Outgoing& ControllerNode::end_cycle(const LoopTiming& timing) noexcept {
  out_.count = 0;
  meas_.t = static_cast<double>(cycle_) * period_;
  const bool complete = fresh_ == kAllInputs;
  if (!complete) ++counters_.incomplete_cycles;

  if (arm_pending_) {
    arm_pending_ = false;
    bool start_ok = true;
    if (kind_ != ControllerKind::kJointPd) start_ok = contouring_->check_start(meas_.q).channel < 0;
    if (fresh_ != kAllInputs || !start_ok) {
      last_refusal_ = RequestRefusal::kBadStart;
      ++counters_.refused_requests;
    } else {
      cycle_run_->reset(meas_);
      mode_ = NodeMode::kArmed;
      ++counters_.arms;
    }
  }

  if (mode_ == NodeMode::kArmed) {
    if (!complete) {
      // A joint whose answer is missing moves on at its estimated rate (pressures keep their
      // last values) and the period runs as usual. Holding the last command instead was far
      // worse: with 3 % of the answers lost, Case 1 broke its normal bound (6.9 mm, 225
      // samples); this keeps it at 1.35 mm (tests/test_answer_loss.cpp).
      for (int j = 0; j < 3; ++j)
        if (!(fresh_ & (1u << j))) meas_.q[j] += last_out_.qd_hat[j] * period_;
    }
    last_out_ = cycle_run_->step(meas_);
    if (!complete) last_out_.flags |= kFlagPredictedInput;
  } else {
    last_out_.control = ControlOutput{};
    last_out_.flags = 0;
    last_out_.spool.setZero();
    last_out_.qd_hat.setZero();
    last_out_.d_hat.setZero();
    last_out_.force_desired.setZero();
    last_out_.force_measured.setZero();
  }

  protocol::ValveCmdMsg cmd;
  cmd.enable = mode_ == NodeMode::kArmed;
  for (std::size_t i = 0; i < 3; ++i) {
    const double s = last_out_.spool[static_cast<Eigen::Index>(i)];
    cmd.spool[i] = cmd.enable ? std::clamp(s, -1.0, 1.0) : 0.0;
  }
  if (codec_.encode(cmd, out_.frames[out_.count]))
    ++out_.count;
  else
    ++counters_.encode_failures;

  protocol::CtrlStatusMsg st;
  st.mode = static_cast<std::uint8_t>(mode_);
  st.controller_kind = static_cast<std::uint8_t>(kind_);
  st.contour = 1;
  st.cycle = cycle_;
  st.exec_time_s = timing.exec_time_s;
  st.max_exec_time_s = timing.max_exec_time_s;
  st.wake_latency_s = timing.wake_latency_s;
  st.overruns = static_cast<std::uint16_t>(std::min<std::uint64_t>(timing.overruns, 65535));
  st.rejected_total = static_cast<std::uint16_t>(std::min<std::uint64_t>(counters_.rejected_total, 65535));
  if (codec_.encode(st, out_.frames[out_.count]))
    ++out_.count;
  else
    ++counters_.encode_failures;

  if (cycle_ % 100 == 0) {
    protocol::CtrlRejectsMsg rj;
    for (std::size_t i = 0; i < rj.counts.size(); ++i)
      rj.counts[i] = static_cast<std::uint16_t>(std::min<std::uint64_t>(counters_.rejected[i + 1], 65535));
    if (codec_.encode(rj, out_.frames[out_.count]))
      ++out_.count;
    else
      ++counters_.encode_failures;
  }

  ControllerTelemetry& tm = telemetry_;
  tm.cycle = cycle_;
  tm.mode = static_cast<std::uint8_t>(mode_);
  tm.inputs_complete = fresh_ == kAllInputs;
  tm.t = meas_.t;
  tm.q = arr(meas_.q);
  tm.p_cap = arr(meas_.p_cap);
  tm.p_rod = arr(meas_.p_rod);
  tm.r_ref = arr(last_out_.control.r_ref);
  tm.eps = arr(last_out_.control.eps);
  tm.bound = arr(last_out_.control.bound);
  tm.qd_hat = arr(last_out_.qd_hat);
  tm.d_hat = arr(last_out_.d_hat);
  tm.force_desired = arr(last_out_.force_desired);
  tm.force_measured = arr(last_out_.force_measured);
  tm.spool = cmd.spool;
  tm.flags = last_out_.flags;
  ++cycle_;
  return out_;
}

}  // namespace exc
