// excavator_sim: the in-process lockstep simulation (firmware cycle + plant in one process).
#include <CLI/CLI.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "lockstep_runner.hpp"
#include "machine_params_toml.hpp"
#include "scenario.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "In-process lockstep simulation of the excavator: the firmware's 1 kHz control cycle drives the\n"
      "MuJoCo + hydraulics plant (0.1 ms step) with commands held between controller steps.\n"
      "Deterministic: the same files and seed give the same output bytes."};
  std::string machine_path = exc::default_machine_params_path();
  std::string scenario_path;
  int case_number = 0;
  std::string controller;
  std::string output_dir;
  double duration = 0.0;
  long long seed = -1;
  bool json = false, quiet = false;
  auto* scenario_opt =
      app.add_option("-s,--scenario", scenario_path, "Scenario file (TOML), e.g. scenarios/hold_pose.toml")
          ->check(CLI::ExistingFile);
  auto* case_opt = app.add_option("-c,--case", case_number,
                                  "The paper's case: 1 = horizontal contour (scenarios/case1_horizontal.toml),\n"
                                  "2 = 45 degree slope (scenarios/case2_slope45.toml)")
                       ->check(CLI::IsMember({1, 2}));
  case_opt->excludes(scenario_opt);
  app.add_option("--controller", controller,
                 "Controller, overriding the scenario's [controller].kind: proposed | smoc | esoc\n"
                 "(the paper's three, Table 2 gains) or joint_pd (joint references only)")
      ->check(CLI::IsMember({"proposed", "smoc", "esoc", "joint_pd"}));
  app.add_option("-m,--machine", machine_path, "Machine parameter file (TOML)")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  app.add_option("-d,--duration", duration, "Simulated seconds (overrides the scenario's duration_s)")
      ->check(CLI::Range(0.001, 3600.0));
  app.add_option("--seed", seed, "Sensor-noise seed (overrides the scenario's seed)")->check(CLI::NonNegativeNumber);
  app.add_option("-o,--output", output_dir,
                 "Folder for <run>.csv (one row per controller sample) and <run>.json; <run> is the\n"
                 "scenario's name, with _<controller> appended when --controller is given");
  app.add_flag("--json", json, "Print the summary as one JSON object on stdout");
  app.add_flag("-q,--quiet", quiet, "No progress on stderr");
  CLI11_PARSE(app, argc, argv);
  if (scenario_path.empty() && case_number == 0) {
    std::cerr << "error: give a scenario: --case 1|2 or --scenario FILE (see --help)\n";
    return 2;
  }
  if (case_number != 0)
    scenario_path = std::string(EXC_SOURCE_DIR) +
                    (case_number == 1 ? "/scenarios/case1_horizontal.toml" : "/scenarios/case2_slope45.toml");

  try {
    const exc::MachineParams machine = exc::load_machine_params(machine_path);
    exc::Scenario sc = exc::load_scenario(scenario_path, machine, controller);
    if (!controller.empty()) sc.name += "_" + controller;
    if (duration > 0.0) {
      sc.duration = duration;
      sc.settle_window = std::min(sc.settle_window, duration);
    }
    if (seed >= 0) sc.seed = static_cast<std::uint64_t>(seed);

    std::ofstream csv;
    exc::RunOptions opt;
    if (!output_dir.empty()) {
      std::filesystem::create_directories(output_dir);
      const std::string path = output_dir + "/" + sc.name + ".csv";
      csv.open(path, std::ios::binary);
      if (!csv) {
        std::cerr << "error: cannot write " << path << "\n";
        return 1;
      }
      opt.csv = &csv;
    }
    if (!quiet)
      opt.progress = [&](double t) {
        std::cerr << "\r" << sc.name << ": " << t << " / " << sc.duration << " s simulated" << std::flush;
      };
    const exc::RunSummary s = exc::run_lockstep(machine, sc, opt);
    if (!quiet) std::cerr << "\n";
    const std::string js = exc::summary_json(sc, s);
    if (!output_dir.empty()) {
      csv.close();
      if (!csv) {
        std::cerr << "error: writing the CSV failed\n";
        return 1;
      }
      std::ofstream(output_dir + "/" + sc.name + ".json") << js << "\n";
    }
    if (json) {
      std::cout << js << "\n";
    } else {
      std::cout << "run " << sc.name << " (controller " << sc.controller << ", seed " << sc.seed
                << "): " << s.simulated_s << " s simulated in " << s.wall_s << " s wall ("
                << s.simulated_s / s.wall_s << "x real time)\n"
                << "  tip error vs reference: max " << s.max_tip_error * 1e3 << " mm, rms " << s.rms_tip_error * 1e3
                << " mm, steady window (" << s.steady_window_start << " s to end) max " << s.steady_max_tip_error * 1e3
                << " mm\n";
      if (sc.contouring()) {
        static const char* ch[3] = {"n", "t", "phi"};
        for (std::size_t i = 0; i < 3; ++i) {
          const double k = i == 2 ? 1.0 : 1e3;  // mm for n and t, rad for phi
          std::cout << "  eps_" << ch[i] << ": max " << s.max_abs_eps[i] * k << ", rms " << s.rms_eps[i] * k
                    << ", steady max " << s.steady_max_abs_eps[i] * k << (i == 2 ? " rad" : " mm")
                    << "; bound violations " << s.bound_violations[i] << " samples\n";
        }
        std::cout << "  d_hat 90 % rise per step (worst joint):";
        for (const auto& st : s.steps) std::cout << " " << st.t << " s: " << st.worst * 1e3 << " ms;";
        std::cout << "\n  velocity estimate rms error " << s.rms_velocity_estimate_error << " rad/s\n";
      }
      std::cout << "  max |spool| " << s.max_abs_spool << " (saturated in " << s.saturated_cycles
                << " cycles), max |cylinder force| " << s.max_abs_cylinder_force << " N, min supply "
                << s.min_supply_pressure / 1e6 << " MPa\n"
                << "  end stop hit: " << (s.end_stop_hit ? "yes" : "no") << ", refused cycles: " << s.refused_cycles
                << "\n";
      if (!output_dir.empty()) std::cout << "  wrote " << output_dir << "/" << sc.name << ".{csv,json}\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
