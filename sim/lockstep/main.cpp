// excavator_sim: the in-process lockstep simulation (firmware cycle + plant in one process).
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "tools/common/cli_checks.hpp"
#include "protocol/dbc.hpp"
#include "sim/faults/fault_cli.hpp"
#include "sim/lockstep/lockstep_runner.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"
#include "sim/scenario/scenario_cli.hpp"

namespace {

// The plant's valve driver at the end of the run, with the keys of excavator_plant's summary.
nlohmann::ordered_json driver_json(const exc::DriverOutcome& d) {
  nlohmann::ordered_json j = {{"valve_commands", d.acted},        {"watchdog_trips", d.trips},
                              {"driver_resets", d.resets},        {"driver_latched_at_end", d.latched},
                              {"driver_neutral_since_s", d.neutral_since_s},
                              {"missed_commands", d.missed_commands},
                              {"late_commands", d.late_commands},
                              {"held_commands", d.held_commands},
                              {"sync_to_actuation_mean_s", d.sync_to_actuation_mean_s},
                              {"sync_to_actuation_max_s", d.sync_to_actuation_max_s}};
  nlohmann::ordered_json& counts = j["command_counts"];
  for (std::size_t i = 0; i < d.counts.size(); ++i)
    counts[exc::protocol::command_count_name(static_cast<exc::protocol::CommandCount>(i))] = d.counts[i];
  return j;
}

std::string driver_text(const exc::DriverOutcome& d) {
  std::string s = "  valve driver: acted on " + std::to_string(d.acted) + " commands, trips " +
                  std::to_string(d.trips) + ", resets " + std::to_string(d.resets) +
                  (d.latched ? ", latched at the end" : "") + ", missed (timing) " + std::to_string(d.missed_commands) +
                  ", held by the valves (timing) " + std::to_string(d.held_commands) +
                  "; not acted on:";
  for (std::size_t i = 0; i + 1 < d.counts.size(); ++i)
    s += std::string(" ") + exc::protocol::command_count_name(static_cast<exc::protocol::CommandCount>(i)) + " " +
         std::to_string(d.counts[i]);
  return s + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "In-process lockstep simulation of the excavator: the firmware's 1 kHz control cycle drives the\n"
      "MuJoCo + hydraulics plant (0.1 ms step) with commands held between controller steps.\n"
      "Deterministic: the same files and seed give the same output bytes."};
  exc::ScenarioChoice choice;
  std::string output_dir;
  bool json = false, quiet = false;
  exc::add_scenario_options(app, choice);
  app.add_option("-o,--output", output_dir,
                 "Folder for <run>.csv (one row per controller sample) and <run>.json; <run> is the\n"
                 "scenario's name, with _<controller> appended when --controller is given");
  double actuation_offset_us = 0.0;
  app.add_option("--actuation-offset-us", actuation_offset_us,
                 "Plant: valve commands take effect this long after the SYNC (synchronous actuation, whole\n"
                 "0.1 ms steps; 0: on arrival)")
      ->check(exc::cli::finite_range(0.0, 5000.0));
  double answer_loss = 0.0;
  app.add_option("--answer-loss", answer_loss,
                 "Lose the plant's whole answer to a SYNC with this probability (seeded, reproducible)")
      ->check(exc::cli::finite_range(0.0, 1.0));
  std::string dropout, blackbox_path;
  app.add_option("--encoder-dropout", dropout,
                 "Lose one encoder's answers in a time window: JOINT:FROM:TO (JOINT boom|arm|bucket, s),\n"
                 "e.g. arm:0.5:0.52");
  double burst_at = -1.0;
  app.add_option("--bad-frame-burst", burst_at,
                 "At this time (s) a third node sends 20 bad encoder frames (corrupt CRC, short, classic\n"
                 "instead of FD, repeated counter) after the period's real answers")
      ->check(exc::cli::finite_range(0.0, 1e6));
  std::vector<std::string> job_sends;
  app.add_option("--send-job", job_sends,
                 "The operator node sends this job file's contour as a job (JOB_HEADER + JOB_POINTS) at this\n"
                 "time: FILE@SECONDS (repeatable); the controller stores it in the file's slot and answers\n"
                 "in JOB_ACK (job ids 1, 2, ... in the order given)")
      ->type_name("FILE@SECONDS");
  app.add_option("--blackbox", blackbox_path,
                 "The controller's black box (every frame it received and sent, candump -L, simulated time)");
  app.add_flag("--json", json, "Print the summary as one JSON object on stdout");
  app.add_flag("-q,--quiet", quiet, "No progress on stderr");
  exc::faults::FaultChoice fault_choice;
  exc::faults::add_fault_options(app, fault_choice,
                                 "on the plant's port, as excavator_plant --inject on the bus: on the frames\n"
                                 "the plant sends (ENC_*, VALVE_STATUS) and receives (SYNC, VALVE_CMD); after\n"
                                 "--answer-loss and --encoder-dropout. The summary (and --json) report what each rule did");
  EXC_CLI_PARSE(app, argc, argv);
  if (!exc::require_scenario(choice)) return 2;
  int dropout_joint = -1;
  double dropout_from = 0, dropout_to = 0;
  if (!dropout.empty()) {
    const auto c1 = dropout.find(':'), c2 = dropout.find(':', c1 == std::string::npos ? c1 : c1 + 1);
    const std::string joint = dropout.substr(0, c1);
    dropout_joint = joint == "boom" ? 0 : joint == "arm" ? 1 : joint == "bucket" ? 2 : -1;
    char* end1 = nullptr;
    char* end2 = nullptr;
    if (c1 != std::string::npos && c2 != std::string::npos) {
      dropout_from = std::strtod(dropout.c_str() + c1 + 1, &end1);
      dropout_to = std::strtod(dropout.c_str() + c2 + 1, &end2);
    }
    if (dropout_joint < 0 || c2 == std::string::npos || end1 != dropout.c_str() + c2 || !end2 || *end2 != '\0' ||
        !(dropout_from >= 0) || !(dropout_to > dropout_from) || !std::isfinite(dropout_to)) {
      std::cerr << "--encoder-dropout: '" << dropout
                << "' is not JOINT:FROM:TO with JOINT boom, arm or bucket and 0 <= FROM < TO (s, finite)\n";
      return 2;
    }
  }

  try {
    const exc::MachineParams machine = exc::load_chosen_machine(choice);
    const exc::Scenario sc = exc::resolve_scenario(choice, machine);

    std::ofstream csv;
    exc::RunOptions opt;
    opt.plant_node.actuation_offset = actuation_offset_us * 1e-6;
    opt.answer_loss = answer_loss;
    opt.dropout_joint = dropout_joint;
    opt.dropout_from_s = dropout_from;
    opt.dropout_to_s = dropout_to;
    opt.bad_frame_burst_at_s = burst_at;
    opt.blackbox_path = blackbox_path;
    for (const std::string& js : job_sends) {
      const auto at = js.rfind('@');
      char* end = nullptr;
      const double t = at == std::string::npos ? -1.0 : std::strtod(js.c_str() + at + 1, &end);
      if (at == std::string::npos || end == js.c_str() + at + 1 || *end != '\0' || !(t >= 0.0) || !std::isfinite(t)) {
        std::cerr << "--send-job: '" << js << "' is not FILE@SECONDS with SECONDS >= 0\n";
        return 2;
      }
      exc::RunOptions::JobSend j;
      j.at_s = t;
      try {
        j.job = exc::load_job_file(js.substr(0, at), machine);
      } catch (const exc::ConfigError& e) {
        std::cerr << "--send-job " << e.what() << "\n";
        return 2;
      }
      j.id = static_cast<std::uint8_t>(opt.jobs.size() + 1);
      opt.jobs.push_back(j);
    }
    opt.faults = exc::faults::parse_fault_options(fault_choice, exc::protocol::load_dbc(opt.dbc_path));
    opt.fault_seed = fault_choice.seed;
    nlohmann::ordered_json faults_json;
    std::string faults_text;
    opt.on_finish = [&](const exc::NodeCounters&, const exc::faults::FaultInjector* inj) {
      if (!inj) return;
      faults_json = inj->json();
      faults_text = "  faults (seed " + std::to_string(fault_choice.seed) + "):\n" + inj->summary();
    };
    exc::DriverOutcome driver;
    opt.on_driver = [&](const exc::DriverOutcome& d) { driver = d; };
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
    nlohmann::ordered_json summary = exc::summary_json(sc, s);
    if (!faults_json.is_null()) summary["faults"] = faults_json;
    summary["valve_driver"] = driver_json(driver);
    const std::string js = summary.dump();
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
      std::cout << exc::summary_text(sc, s) << driver_text(driver) << faults_text;
      if (!output_dir.empty()) std::cout << "  wrote " << output_dir << "/" << sc.name << ".{csv,json}\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
