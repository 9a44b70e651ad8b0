#include "lockstep_runner.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <random>
#include <limits>
#include <memory>
#include <stdexcept>
#include <sstream>

#include "blackbox_drain.hpp"
#include "blackbox_ring.hpp"
#include "controller_node.hpp"
#include "dbc.hpp"
#include "fault_injecting_port.hpp"
#include "fault_rules.hpp"
#include "frame_codec.hpp"
#include "memory_bus.hpp"
#include "node_filters.hpp"
#include "plant.hpp"
#include "plant_driver.hpp"
#include "plant_node.hpp"
#include "recording_port.hpp"

namespace exc {

namespace {
// Drained every period on the same thread: a period's frames (at most a few dozen) always fit.
constexpr std::size_t kLockstepBlackBoxCapacity = 1024;
}  // namespace

RunSummary run_lockstep(const MachineParams& machine, const Scenario& sc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  const protocol::Dbc dbc = protocol::load_dbc(opt.dbc_path);
  plant::PlantConfig pc;
  pc.mjcf.timestep = opt.plant_step;
  pc.seed = sc.seed;
  plant::Plant plant(machine, pc);
  plant.set_joint_state({sc.q_initial[0], sc.q_initial[1], sc.q_initial[2]}, {0, 0, 0});
  plant.balance_pressures_for_rest();
  plant::PlantNode plant_node(plant, dbc, opt.plant_node);
  SyncedPlant synced(plant_node, sc, std::lround(opt.period / opt.plant_step));
  ControllerNode controller(machine, dbc, sc, opt.period);

  // The same frames as on a bus, carried in memory: controller, plant and operator nodes (and a
  // fault injector).
  hal::MemoryBus bus;
  hal::CanPort& cport_bus = bus.add_port("controller", protocol::controller_rx_ids(dbc));
  hal::CanPort& pport_bus = bus.add_port("plant", protocol::plant_rx_ids(dbc));
  hal::CanPort& oport = bus.add_port("operator");
  hal::CanPort& iport = bus.add_port("injector");
  // The fault injector on the plant's port, on the plant's clock, as in excavator_plant.
  std::int64_t plant_now_ns = 0;
  std::unique_ptr<faults::FaultInjectingPort> faulty;
  if (!opt.faults.empty()) {
    faults::require_rules_apply(opt.faults, faults::plant_tx_ids(dbc), protocol::plant_rx_ids(dbc), "plant");
    faulty = std::make_unique<faults::FaultInjectingPort>(pport_bus, opt.faults, opt.fault_seed,
                                                          faults::FaultClock::reading(&plant_now_ns));
  }
  hal::CanPort& pport = faulty ? static_cast<hal::CanPort&>(*faulty) : pport_bus;

  // The black box sits on the controller's port, as in the controller program.
  std::int64_t sim_now_ns = 0;
  std::unique_ptr<BlackBoxRing<kLockstepBlackBoxCapacity>> ring;
  std::unique_ptr<BlackBoxDrain<BlackBoxRing<kLockstepBlackBoxCapacity>>> drain;
  std::unique_ptr<RecordingPort<BlackBoxRing<kLockstepBlackBoxCapacity>>> recorder;
  if (!opt.blackbox_path.empty()) {
    ring = std::make_unique<BlackBoxRing<kLockstepBlackBoxCapacity>>();
    drain = std::make_unique<BlackBoxDrain<BlackBoxRing<kLockstepBlackBoxCapacity>>>(
        *ring, opt.blackbox_path, hal::log_interface_name(cport_bus.name()));
    recorder = std::make_unique<RecordingPort<BlackBoxRing<kLockstepBlackBoxCapacity>>>(cport_bus, *ring, &sim_now_ns);
  }
  hal::CanPort& cport = recorder ? static_cast<hal::CanPort&>(*recorder) : cport_bus;
  const auto id_of = [&](const char* name) { return dbc.find(name)->id; };
  const std::array<std::uint32_t, 3> enc_ids{id_of("ENC_BOOM"), id_of("ENC_ARM"), id_of("ENC_BUCKET")};
  const auto period_ns = static_cast<std::int64_t>(std::llround(opt.period * 1e9));
  const std::int64_t burst_cycle =
      opt.bad_frame_burst_at_s >= 0 ? std::llround(opt.bad_frame_burst_at_s / opt.period) : -1;
  protocol::FrameCodec operator_codec(dbc);
  protocol::Frame f;
  protocol::OperatorCmdMsg arm;
  arm.request = 1;
  operator_codec.encode(arm, f);
  oport.send(f);  // armed from the first period, as the bench's operator does

  RunMetrics metrics(sc, opt.csv);
  std::mt19937_64 rng(sc.seed ^ 0x5eedu);
  std::uniform_real_distribution<double> loss(0.0, 1.0);
  const auto n_cycles = static_cast<std::uint64_t>(std::llround(sc.duration / opt.period));
  for (std::uint64_t k = 0; k < n_cycles; ++k) {
    sim_now_ns = static_cast<std::int64_t>(k) * period_ns;
    const double t = static_cast<double>(k) * opt.period;
    cport.send(controller.begin_cycle());
    while (pport.receive(f)) {
      if (const auto sync = plant_node.on_frame(f)) {
        plant_now_ns = static_cast<std::int64_t>(*sync) * period_ns;
        const auto& answers = synced.on_sync(*sync);
        if (opt.answer_loss > 0.0 && loss(rng) < opt.answer_loss) continue;
        const bool dropout = opt.dropout_joint >= 0 && t >= opt.dropout_from_s && t < opt.dropout_to_s;
        for (std::size_t i = 0; i < answers.count; ++i) {
          if (dropout && answers.frames[i].id == enc_ids[static_cast<std::size_t>(opt.dropout_joint)]) continue;
          pport.send(answers.frames[i]);
        }
        if (static_cast<std::int64_t>(k) == burst_cycle) {
          for (std::size_t i = 0; i < answers.count; ++i) {
            const protocol::Frame& a = answers.frames[i];
            if (a.id == enc_ids[0]) {
              protocol::Frame bad_crc = a;
              bad_crc.data[0] ^= 0x01;
              for (int r = 0; r < 5; ++r) iport.send(bad_crc), iport.send(a);  // corrupt CRC; repeated counter
            } else if (a.id == enc_ids[1]) {
              protocol::Frame short_frame = a;
              short_frame.len = 4;
              for (int r = 0; r < 5; ++r) iport.send(short_frame);
            } else if (a.id == enc_ids[2]) {
              protocol::Frame classic = a;
              classic.flags = 0;
              for (int r = 0; r < 5; ++r) iport.send(classic);
            }
          }
        }
      }
    }
    while (cport.receive(f)) controller.on_frame(f);
    const auto& out = controller.end_cycle();
    for (std::size_t i = 0; i < out.count; ++i) cport.send(out.frames[i]);
    while (oport.receive(f)) {
    }

    const plant::PlantTruth& truth = synced.truth();
    metrics.add(controller.telemetry(), truth);
    if (opt.on_sample) {
      Sample smp{controller.last_measurement(), controller.last_output(),
                 Vec3(truth.qd[0], truth.qd[1], truth.qd[2]),
                 Vec3(truth.d_true[0], truth.d_true[1], truth.d_true[2])};
      opt.on_sample(smp);
    }
    if (drain) drain->pump();
    if (opt.progress && (k + 1) % 1000 == 0) opt.progress(static_cast<double>(k + 1) * opt.period);
  }
  if (drain) {
    const BlackBoxCounts box = drain->stop();
    if (box.dropped || box.refused)
      throw std::runtime_error(opt.blackbox_path + ": black box incomplete (" + std::to_string(box.dropped) +
                               " dropped, " + std::to_string(box.refused) + " refused)");
  }
  if (opt.on_finish) opt.on_finish(controller.counters(), faulty ? &faulty->injector() : nullptr);
  RunSummary s = metrics.finish(opt.period);
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

}  // namespace exc
