#include "lockstep_runner.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <random>
#include <limits>
#include <sstream>

#include "controller_node.hpp"
#include "dbc.hpp"
#include "frame_codec.hpp"
#include "memory_bus.hpp"
#include "node_filters.hpp"
#include "plant.hpp"
#include "plant_driver.hpp"
#include "plant_node.hpp"

namespace exc {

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

  // The same frames as on a bus, carried in memory: controller, plant and operator nodes.
  hal::MemoryBus bus;
  hal::CanPort& cport = bus.add_port("controller", protocol::controller_rx_ids(dbc));
  hal::CanPort& pport = bus.add_port("plant", protocol::plant_rx_ids(dbc));
  hal::CanPort& oport = bus.add_port("operator");
  protocol::FrameCodec operator_codec(dbc);
  protocol::Frame f;
  protocol::OperatorCmdMsg arm;
  arm.request = 1;
  operator_codec.encode(arm, f);
  oport.send(f);  // armed from the first period, as the bench's operator does

  RunMetrics metrics(sc, controller.task_transform(), opt.csv);
  std::mt19937_64 rng(sc.seed ^ 0x5eedu);
  std::uniform_real_distribution<double> loss(0.0, 1.0);
  const auto n_cycles = static_cast<std::uint64_t>(std::llround(sc.duration / opt.period));
  for (std::uint64_t k = 0; k < n_cycles; ++k) {
    cport.send(controller.begin_cycle());
    while (pport.receive(f)) {
      if (const auto sync = plant_node.on_frame(f)) {
        const auto& answers = synced.on_sync(*sync);
        if (opt.answer_loss > 0.0 && loss(rng) < opt.answer_loss) continue;
        for (std::size_t i = 0; i < answers.count; ++i) pport.send(answers.frames[i]);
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
    if (opt.progress && (k + 1) % 1000 == 0) opt.progress(static_cast<double>(k + 1) * opt.period);
  }
  RunSummary s = metrics.finish(opt.period);
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

}  // namespace exc
