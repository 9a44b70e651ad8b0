// excavator_operator: the operator node on the bus, from a shell. Sends an arm or disarm request
// (OPERATOR_CMD) and, with --wait-mode, watches the controller's CTRL_STATUS until it reports that
// mode, asking again every --retry-ms meanwhile (in real time the controller refuses an arm in a
// period without every sensor answer, as the bench's operator knows). --status only listens.
//
// E2E: OPERATOR_CMD carries an alive counter the controller checks (a repeated one is rejected),
// so separate invocations must not start from the same counter: --counter-file keeps the next
// counter between them, as an operator panel keeps its own.
#include <CLI/CLI.hpp>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "bus_cli.hpp"
#include "cli_checks.hpp"
#include "controller_node.hpp"
#include "dbc.hpp"
#include "frame_codec.hpp"
#include "rt_clock.hpp"
#include "supervisor.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

constexpr const char* kModeNames[] = {"init", "ready", "armed", "safe"};

std::string mode_name(unsigned m) { return m < 4 ? kModeNames[m] : "mode " + std::to_string(m); }

std::string fault_list(std::uint16_t faults) {
  std::string s;
  for (std::size_t i = 0; i < exc::kFaultCount; ++i)
    if (faults & (1u << i)) s += (s.empty() ? "" : ",") + std::string(exc::fault_name(static_cast<exc::Fault>(i)));
  return s.empty() ? "none" : s;
}

std::string describe(const exc::protocol::CtrlStatusMsg& st) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "mode %s at cycle %u, faults 0x%04x (%s), first fault %s, fault cycle %u",
                mode_name(st.mode).c_str(), st.cycle, st.faults, fault_list(st.faults).c_str(),
                st.first_fault ? exc::fault_name(static_cast<exc::Fault>(st.first_fault - 1)) : "none", st.fault_cycle);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "excavator_operator: the operator node on the CAN bus. Sends one OPERATOR_CMD (--arm or --disarm)\n"
      "and, with --wait-mode, watches the controller's CTRL_STATUS until it reports that mode, asking again\n"
      "every --retry-ms (each request with the next alive counter); --status prints the controller's status\n"
      "and sends nothing. Prints the status it ended on.\n"
      "Exit status: 0 sent (with --wait-mode: the mode reached; --status: a status heard); 1 the mode was\n"
      "not reached (or no status heard) within --timeout-s, or the bus refused the frame; 2 bad options or a\n"
      "bus that cannot be opened."};
  exc::BusChoice bus;
  exc::add_bus_options(app, bus);
  bool arm = false, disarm = false, status = false;
  auto* arm_opt = app.add_flag("--arm", arm, "Request arm (Request = 1)");
  auto* disarm_opt = app.add_flag("--disarm", disarm, "Request disarm (Request = 2)");
  auto* status_opt = app.add_flag("--status", status, "Send nothing: print one CTRL_STATUS of the controller");
  arm_opt->excludes(disarm_opt)->excludes(status_opt);
  disarm_opt->excludes(status_opt);
  std::string controller, wait_mode, counter_file;
  app.add_option("--controller", controller,
                 "ControllerSelect of the arm request (default: the controller's configured one)")
      ->check(CLI::IsMember({"proposed", "smoc", "esoc", "joint_pd"}))
      ->needs(arm_opt);
  int contour = 0;
  app.add_option("--contour", contour, "ContourSelect of the arm request (0: the configured contour)")
      ->check(CLI::Range(0, 15))
      ->capture_default_str();
  app.add_option("--wait-mode", wait_mode,
                 "Watch CTRL_STATUS until the controller reports this mode, asking again every --retry-ms")
      ->check(CLI::IsMember({"init", "ready", "armed", "safe"}))
      ->excludes(status_opt);
  double timeout_s = 3.0, retry_ms = 50.0;
  app.add_option("--timeout-s", timeout_s, "Longest wait for --wait-mode or --status")
      ->check(exc::cli::finite_range(0.01, 600.0))
      ->capture_default_str();
  app.add_option("--retry-ms", retry_ms, "With --wait-mode: the gap between requests")
      ->check(exc::cli::finite_range(1.0, 10000.0))
      ->capture_default_str();
  app.add_option("--counter-file", counter_file,
                 "Keeps the alive counter between invocations: read (if it exists) for the first request,\n"
                 "the next one written back at exit");
  int alive_counter = 0;
  app.add_option("--alive-counter", alive_counter, "Alive counter of the first request when no --counter-file holds one")
      ->check(CLI::Range(0, 14))
      ->capture_default_str();
  EXC_CLI_PARSE(app, argc, argv);
  if (!arm && !disarm && !status) {
    std::cerr << "excavator_operator: give --arm, --disarm or --status (see --help)\n";
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  try {
    const exc::protocol::Dbc dbc = exc::protocol::load_dbc(bus.dbc_path);
    const exc::protocol::MessageDef* status_def = dbc.find("CTRL_STATUS");
    if (!status_def) throw std::runtime_error("the DBC has no CTRL_STATUS");
    const auto port = exc::open_bus_port(exc::parse_bus_option(bus.bus), {status_def->id}, "operator");
    exc::protocol::FrameCodec codec(dbc);
    exc::protocol::Frame f;

    if (!counter_file.empty()) {
      std::ifstream in(counter_file);
      int c = -1;
      if (in && (in >> c)) {
        if (c < 0 || c > 14) throw std::runtime_error(counter_file + ": alive counter " + std::to_string(c) + " outside 0..14");
        alive_counter = c;
      }
    }
    // The codec numbers from 0: frames encoded and not sent bring it to the counter wanted.
    exc::protocol::OperatorCmdMsg req;
    req.request = arm ? 1 : 2;
    req.controller_select = controller.empty() ? 0 : static_cast<std::uint8_t>(exc::controller_kind_from_name(controller));
    req.contour_select = static_cast<std::uint8_t>(contour);
    for (int i = 0; i < alive_counter; ++i) codec.encode(req, f);
    int next_counter = alive_counter;
    unsigned sent = 0;
    bool refused = false;
    auto send_request = [&] {
      if (!codec.encode(req, f)) throw std::runtime_error("cannot encode the request");
      const int counter = next_counter;
      next_counter = (next_counter + 1) % 15;
      if (port->send(f) != exc::hal::SendResult::kOk) {
        refused = true;
        std::cout << "excavator_operator: the bus refused the request (alive counter " << counter << ")\n";
        return;
      }
      ++sent;
      std::cout << "excavator_operator: sent " << (arm ? "arm" : "disarm") << " (alive counter " << counter << ") on "
                << port->name() << std::endl;
    };
    auto save_counter = [&] {
      if (counter_file.empty()) return;
      std::ofstream out(counter_file, std::ios::trunc);
      out << next_counter << "\n";
      if (!out) throw std::runtime_error(counter_file + ": cannot write");
    };

    if (!status) send_request();
    if (!status && wait_mode.empty()) {
      save_counter();
      return refused ? 1 : 0;
    }
    unsigned want = 0;
    for (unsigned m = 0; m < 4; ++m)
      if (wait_mode == kModeNames[m]) want = m;
    const std::int64_t t0 = exc::hal::monotonic_ns();
    const std::int64_t give_up = t0 + static_cast<std::int64_t>(timeout_s * 1e9);
    const auto retry_ns = static_cast<std::int64_t>(retry_ms * 1e6);
    std::int64_t last_ask = t0;
    std::optional<exc::protocol::CtrlStatusMsg> last;
    bool done = false;
    exc::protocol::Decoded d;
    std::uint64_t statuses = 0;
    while (!done && !g_stop && exc::hal::monotonic_ns() < give_up) {
      if (port->wait_readable(std::chrono::milliseconds(5)))
        while (!done && port->receive(f))
          if (codec.decode(f, d) == exc::protocol::Reject::kNone && d.kind == exc::protocol::MessageKind::kCtrlStatus) {
            last = d.ctrl_status;
            ++statuses;
            done = status || d.ctrl_status.mode == want;
          }
      if (!done && !status && exc::hal::monotonic_ns() - last_ask >= retry_ns) {
        send_request();
        last_ask = exc::hal::monotonic_ns();
      }
    }
    save_counter();
    const double waited = static_cast<double>(exc::hal::monotonic_ns() - t0) * 1e-9;
    if (!last) {
      std::cout << "excavator_operator: no CTRL_STATUS heard in " << waited << " s (is the controller running?)\n";
      return 1;
    }
    std::cout << "excavator_operator: controller " << describe(*last);
    if (!status) std::cout << "; " << sent << " request(s) sent";
    std::cout << std::endl;
    if (!done) {
      std::cout << "excavator_operator: the controller did not report mode " << wait_mode << " within " << timeout_s
                << " s\n";
      return 1;
    }
    return refused ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "excavator_operator: " << e.what() << "\n";
    return 2;
  }
}
