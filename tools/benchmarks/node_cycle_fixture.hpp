#pragma once
// The whole controller period as the ECU runs it, without the bus: SYNC encoded; the three
// encoder frames and the valve status decoded and E2E-checked; observer, contouring law and
// force loop; valve command and status encoded. The plant's frames are encoded once, for 65536
// periods (whole turns of the P05 alive counter, the answers' 15- and 7-bit SYNC cycles and the
// valve driver's 16-bit LastCmdCycle), and fed again in turn, so the measured time is the controller's
// alone. Case 1 with the proposed controller, armed; the operator's heartbeat every 50 periods.
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware/node/controller_node.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "machine_params/sensor_scaling.hpp"
#include "sim/scenario/scenario.hpp"

namespace exc::benchmarks {

class NodeCycleFixture {
 public:
  // The machine follows Case 1's reference exactly (the encoders give the inverse kinematics of
  // the contour at each period), so the node stays armed with errors inside their bounds, as on
  // a working machine. Every kRing periods the operator re-arms it and the contour starts over:
  // one period in kRing runs the arm path too.
  NodeCycleFixture()
      : machine_(load_machine_params(default_machine_params_path())),
        dbc_(protocol::load_dbc(EXC_SOURCE_DIR "/config/excavator.dbc")),
        sc_(load_scenario(EXC_SOURCE_DIR "/scenarios/case1_horizontal.toml", machine_)),
        node_(machine_, dbc_, sc_.controller, 1e-3),
        panel_(dbc_),
        ring_(kRing) {
    protocol::FrameCodec plant(dbc_);
    const ExcavatorModel model(machine_);
    for (std::size_t k = 0; k < kRing; ++k) {
      const Vec3 q = sc_.reference_joint_pose(model, static_cast<double>(k) * 1e-3);
      for (int j = 0; j < 3; ++j) {
        protocol::EncoderMsg e;
        e.position_counts = encoder_rad_to_counts(q[j], machine_.sensors);
        e.sync_cycle = static_cast<std::uint32_t>(k);
        plant.encode(j, e, ring_[k][static_cast<std::size_t>(j)]);
      }
      protocol::ValveStatusMsg v;
      v.sync_cycle = static_cast<std::uint32_t>(k);
      v.last_cmd_cycle = static_cast<std::uint32_t>(k - 1);
      for (std::size_t i = 0; i < 3; ++i) {
        v.p_cap_counts[i] = static_cast<std::uint16_t>(20000 + k % 15);
        v.p_rod_counts[i] = 12000;
      }
      plant.encode(v, ring_[k][3]);
    }
    request(1);
    period();
    if (node_.mode() != NodeMode::kArmed) throw std::runtime_error("the node did not arm");
  }

  // One period; returns something of the output so that the work cannot be optimised away.
  std::size_t period() noexcept {
    node_.begin_cycle();
    if (k_ == 0 && node_.mode() == NodeMode::kArmed) {
      request(2);  // disarm, then arm: the contour starts over from the ring's first pose
      request(1);
    }
    if (k_ % kHeartbeatPeriods == 0) heartbeat();
    for (const auto& f : ring_[k_]) node_.on_frame(f);
    k_ = (k_ + 1) % kRing;
    return node_.end_cycle().count;
  }
  const ControllerNode& node() const noexcept { return node_; }
  // False if the supervisor stopped the control (the measurement would then be of the neutral path).
  bool armed() const noexcept { return node_.mode() == NodeMode::kArmed; }

 private:
  // Whole turns of the P05 alive counter (256), the answers' SYNC cycles (32768, 128) and LastCmdCycle (65536).
  static constexpr std::size_t kRing = 65536;
  static constexpr std::size_t kHeartbeatPeriods = 50;  // the machine file's 50 ms
  MachineParams machine_;
  protocol::Dbc dbc_;
  Scenario sc_;
  ControllerNode node_;
  protocol::FrameCodec panel_;
  std::vector<std::array<protocol::Frame, 4>> ring_;
  void heartbeat() noexcept {
    protocol::OperatorCmdMsg m;
    protocol::Frame f;
    if (panel_.encode(m, f)) node_.on_frame(f);
  }
  void request(std::uint8_t what) noexcept {
    heartbeat();  // first: an arm counts only as an edge
    protocol::OperatorCmdMsg m;
    m.request = what;
    protocol::Frame f;
    if (panel_.encode(m, f)) node_.on_frame(f);
  }
  std::size_t k_ = 0;
};

}  // namespace exc::benchmarks
