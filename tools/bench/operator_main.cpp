// excavator_operator: the operator node on the bus, from a shell. OPERATOR_CMD doubles as the
// operator's heartbeat: Request 0 (none) every heartbeat period (the machine file's
// [operator] heartbeat_period_ms), and a request (arm, disarm, emergency stop) at once as a frame
// of its own. The controller acts on an arm only as an edge (the previous OPERATOR_CMD it accepted
// carried Request 0), so every request goes out right behind a heartbeat. Once it has heard the
// operator, the controller goes safe when no OPERATOR_CMD arrives for heartbeat_timeout_ms:
// --hold keeps the heartbeat going (and prints the controller's mode changes) for as long as the
// operator stays.
//
// With --wait-mode it watches the controller's CTRL_STATUS until it reports that mode, sending
// the heartbeat meanwhile and the request again (behind a heartbeat) every --retry-ms (in real
// time the controller refuses an arm in a period without every sensor answer). --status only
// listens.
//
// E2E: OPERATOR_CMD carries an alive counter the controller checks (a repeated one is rejected),
// so separate invocations must not start from the same counter: --counter-file keeps the next
// counter between them, as an operator panel keeps its own. Heartbeats take counters too. Two
// invocations at the same time are two senders with one counter each: the controller rejects
// them (run one, e.g. --arm --wait-mode armed --hold 0).
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "tools/common/bus_cli.hpp"
#include "tools/common/cli_checks.hpp"
#include "firmware/job/job_definition.hpp"
#include "tools/common/job_frames.hpp"
#include "firmware/node/controller_node.hpp"
#include "firmware/node/controller_kind.hpp"
#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "hal/rt_clock.hpp"
#include "sim/scenario/scenario.hpp"
#include "firmware/supervisor/supervisor.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

constexpr auto& kModeNames = exc::kSupervisorModeNames;
constexpr unsigned kModeCount = std::size(kModeNames);
// Between a request's heartbeat and the request: two controller periods, so that the heartbeat
// is accepted (and the arm is an edge) even by a controller that takes one OPERATOR_CMD a period.
constexpr std::int64_t kEdgeGapNs = 2'000'000;

std::string mode_name(unsigned m) { return m < kModeCount ? kModeNames[m] : "mode " + std::to_string(m); }

std::string fault_list(std::uint32_t faults) {
  std::string s;
  for (std::size_t i = 0; i < exc::kFaultCount; ++i)
    if (faults & (1u << i)) s += (s.empty() ? "" : ",") + std::string(exc::fault_name(static_cast<exc::Fault>(i)));
  return s.empty() ? "none" : s;
}

std::string describe(const exc::protocol::CtrlStatusMsg& st) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "mode %s at cycle %u, faults 0x%08x (", mode_name(st.mode).c_str(), st.cycle,
                static_cast<unsigned>(st.faults));
  std::string s = buf;
  s += fault_list(st.faults) + "), first fault ";
  s += st.first_fault && st.first_fault <= exc::kFaultCount ? exc::fault_name(static_cast<exc::Fault>(st.first_fault - 1))
                                                            : (st.first_fault ? "unknown" : "none");
  s += ", fault cycle " + std::to_string(st.fault_cycle);
  return s;
}

const char* request_name(exc::protocol::OperatorRequest r) {
  switch (r) {
    case exc::protocol::OperatorRequest::kNone: return "heartbeat";
    case exc::protocol::OperatorRequest::kArm: return "arm";
    case exc::protocol::OperatorRequest::kDisarm: return "disarm";
    case exc::protocol::OperatorRequest::kEstop: return "estop";
  }
  return "?";
}

// The alive counters an invocation starts from and leaves behind: OPERATOR_CMD's (P01, 0..14),
// and the job messages' (P05, 0..255), so that the next invocation's frames are new to the
// controller's E2E check.
struct Counters {
  int op = 0, job_header = 0, job_points = 0;
};

// --counter-file: readable and writable where it exists, else creatable; in it (if anything)
// OPERATOR_CMD's counter in 0..14, optionally followed by JOB_HEADER's and JOB_POINTS' in
// 0..255. Checked before the bus is opened, so a bad file sends nothing.
std::optional<Counters> read_counter_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(path, ec)) {
    if (!fs::is_regular_file(path, ec)) throw std::invalid_argument("--counter-file " + path + ": not a regular file");
    if (::access(path.c_str(), R_OK | W_OK) != 0)
      throw std::invalid_argument("--counter-file " + path + ": not readable and writable");
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto b = text.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return std::nullopt;  // empty: as if it did not exist
    const auto e = text.find_last_not_of(" \t\r\n");
    std::istringstream words(text.substr(b, e - b + 1));
    std::string word;
    Counters out;
    int* slots[] = {&out.op, &out.job_header, &out.job_points};
    const int max[] = {14, 255, 255};
    for (std::size_t i = 0; words >> word; ++i) {
      if (i == 3) throw std::invalid_argument("--counter-file " + path + ": more than three counters");
      int c = -1;
      std::size_t used = 0;
      try {
        c = std::stoi(word, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != word.size())
        throw std::invalid_argument("--counter-file " + path + ": '" + word + "' is not an alive counter (0.." +
                                    std::to_string(max[i]) + ")");
      if (c < 0 || c > max[i])
        throw std::invalid_argument("--counter-file " + path + ": alive counter " + std::to_string(c) + " outside 0.." +
                                    std::to_string(max[i]));
      *slots[i] = c;
    }
    return out;
  }
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec) || ::access(dir.c_str(), W_OK | X_OK) != 0)
    throw std::invalid_argument("--counter-file " + path + ": cannot be created (folder " + dir.string() +
                                " missing or not writable)");
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "excavator_operator: the operator node on the CAN bus, from a shell.\n"
      "\n"
      "OPERATOR_CMD is both the operator's requests and its heartbeat: Request 0 (none) every heartbeat\n"
      "period (the machine file's [operator] heartbeat_period_ms, 50 ms; --heartbeat-ms overrides), and a\n"
      "request at once as a frame of its own: --arm (1), --disarm (2), --estop (3, the controller goes safe\n"
      "in that period). The controller acts on an arm only as an edge (the OPERATOR_CMD it accepted before\n"
      "carried Request 0), so each request goes out 2 ms behind a heartbeat. Once it has heard the operator,\n"
      "the controller goes safe (fault operator_heartbeat) when no OPERATOR_CMD arrives for the machine file's\n"
      "heartbeat_timeout_ms (200 ms): to keep the controller armed, keep the heartbeat going with --hold.\n"
      "\n"
      "  --arm | --disarm | --estop   send a heartbeat, then the request, and exit (unless --wait-mode/--hold)\n"
      "  --wait-mode MODE             then watch CTRL_STATUS until the controller reports MODE, sending the\n"
      "                               heartbeat meanwhile and the request again every --retry-ms\n"
      "  --hold SECONDS               then keep sending heartbeats for SECONDS (0: until SIGINT/SIGTERM),\n"
      "                               printing each controller mode change; alone: heartbeats only\n"
      "  --status                     send nothing: print one CTRL_STATUS of the controller\n"
      "  --job FILE                   first send a job file's contour (scenarios/jobs/*.toml) as a job and print\n"
      "                               the controller's JOB_ACK (accepted, or why not); --arm --contour SLOT runs it\n"
      "\n"
      "Every frame carries the next alive counter (OPERATOR_CMD 0..14, the job frames 0..255); --counter-file\n"
      "keeps them between invocations (without it a second run's frames repeat the first's counters).\n"
      "Run one operator at a time: two at once are two senders, whose frames the controller rejects.\n"
      "Lockstep controllers count time in periods and run ahead of the wall clock --hold paces by; a lockstep\n"
      "excavator_plant holds its answers while the operator lags (its --operator-wait-s), so the lockstep\n"
      "pair then runs at the heartbeat's pace (at most 100 periods per heartbeat) and stays armed.\n"
      "\n"
      "Exit status: 0 sent (with --wait-mode: the mode reached; --status: a status heard; --hold: held to the\n"
      "end or to a signal; --job: the job accepted); 1 the mode was not reached (or no status heard) within\n"
      "--timeout-s, the job refused or not answered, or the bus refused a frame; 2 bad options, a bad machine,\n"
      "job or counter file, or a bus that cannot be opened."};
  app.footer(
      "Examples:\n"
      "  excavator_operator --bus udp --arm --wait-mode armed --hold 0      # arm, then stay until Ctrl-C\n"
      "  excavator_operator --bus udp --job scenarios/jobs/case2_slope45.toml --counter-file /tmp/op.counter\n"
      "  excavator_operator --bus udp --estop\n"
      "  excavator_operator --bus udp --status");
  exc::BusChoice bus;
  exc::add_bus_options(app, bus);
  bool arm = false, disarm = false, estop = false, status = false;
  auto* arm_opt = app.add_flag("--arm", arm, "Request arm (Request = 1), behind a heartbeat");
  auto* disarm_opt = app.add_flag("--disarm", disarm, "Request disarm (Request = 2), behind a heartbeat");
  auto* status_opt = app.add_flag("--status", status, "Send nothing: print one CTRL_STATUS of the controller");
  auto* estop_opt = app.add_flag("--estop", estop, "Request an emergency stop (Request = 3), behind a heartbeat");
  arm_opt->excludes(disarm_opt)->excludes(status_opt)->excludes(estop_opt);
  disarm_opt->excludes(status_opt)->excludes(estop_opt);
  estop_opt->excludes(status_opt);
  std::string controller, wait_mode, counter_file;
  app.add_option("--controller", controller,
                 "ControllerSelect of the arm request (default: the controller's configured one)")
      ->check(CLI::IsMember(exc::controller_kind_names()))
      ->needs(arm_opt);
  int contour = 0;
  app.add_option("--contour", contour, "ContourSelect of the arm request: the job slot to run (0: keep the active one)")
      ->check(CLI::Range(0, 16))
      ->needs(arm_opt)
      ->capture_default_str();
  std::string job_file;
  int job_id = 1, job_slot = 0;
  auto* job_opt = app.add_option("--job", job_file,
                                 "Send this job file's contour as a job (JOB_HEADER + JOB_POINTS, one frame per the DBC's\n"
                                 "GenMsgDelayTime) and print the controller's JOB_ACK; before the request, if any")
                      ->check(CLI::ExistingFile);
  app.add_option("--job-id", job_id, "JobId of the transfer (the controller's answer names it)")
      ->check(CLI::Range(0, 255))
      ->needs(job_opt)
      ->capture_default_str();
  app.add_option("--slot", job_slot, "Store the job in this slot (1..16) instead of the job file's")
      ->check(CLI::Range(1, 16))
      ->needs(job_opt);
  auto* wait_opt = app.add_option("--wait-mode", wait_mode,
                                  "Watch CTRL_STATUS until the controller reports this mode, sending the heartbeat and\n"
                                  "asking again every --retry-ms (needs --arm, --disarm or --estop)")
                       ->check(CLI::IsMember(std::vector<std::string>(std::begin(kModeNames), std::end(kModeNames))))
                       ->excludes(status_opt);
  double timeout_s = 3.0, retry_ms = 50.0, hold_s = -1.0, heartbeat_ms = 0.0;
  auto* timeout_opt = app.add_option("--timeout-s", timeout_s, "Longest wait for --wait-mode or --status")
                          ->check(exc::cli::finite_range(0.01, 600.0))
                          ->capture_default_str();
  app.add_option("--retry-ms", retry_ms, "With --wait-mode: the gap between requests")
      ->check(exc::cli::finite_range(1.0, 10000.0))
      ->needs(wait_opt)
      ->capture_default_str();
  app.add_option("--counter-file", counter_file,
                 "Keeps the alive counter between invocations: read (if it exists) for the first frame,\n"
                 "the next one written back at exit");
  int alive_counter = 0;
  app.add_option("--alive-counter", alive_counter, "Alive counter of the first frame when no --counter-file holds one")
      ->check(CLI::Range(0, 14))
      ->capture_default_str();
  auto* hold_opt = app.add_option("--hold", hold_s,
                                  "Keep sending heartbeats every heartbeat period for SECONDS after the request (and after\n"
                                  "--wait-mode), printing the controller's mode changes; 0: until SIGINT/SIGTERM")
                       ->check(exc::cli::finite_range(0.0, 604800.0))
                       ->type_name("SECONDS")
                       ->excludes(status_opt);
  std::string machine_path = exc::default_machine_params_path();
  auto* machine_opt = app.add_option("-m,--machine", machine_path,
                                     "Machine parameter file (TOML): the heartbeat period ([operator] heartbeat_period_ms)")
                          ->check(CLI::ExistingFile)
                          ->capture_default_str();
  app.add_option("--heartbeat-ms", heartbeat_ms, "Heartbeat period, instead of the machine file's (the file is then not read)")
      ->check(exc::cli::finite_range(1.0, 10000.0))
      ->excludes(machine_opt);
  EXC_CLI_PARSE(app, argc, argv);
  const bool request = arm || disarm || estop;
  const bool hold = hold_opt->count() > 0;
  const bool job = !job_file.empty();
  if (!request && !status && !hold && !job) {
    std::cerr << "excavator_operator: give --arm, --disarm, --status or --job FILE (or --estop; --hold SECONDS for "
                 "heartbeats only; see --help)\n";
    return 2;
  }
  if (job && status) {
    std::cerr << "excavator_operator: --job: --status sends nothing\n";
    return 2;
  }
  if (!wait_mode.empty() && !request) {
    std::cerr << "excavator_operator: --wait-mode: needs a request to send (--arm, --disarm or --estop)\n";
    return 2;
  }
  if (timeout_opt->count() > 0 && wait_mode.empty() && !status && !job) {
    std::cerr << "excavator_operator: --timeout-s: only with --wait-mode, --status or --job\n";
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);

  try {
    // Everything that can be refused is checked before the bus is opened.
    double heartbeat_period_s = heartbeat_ms * 1e-3;
    std::optional<exc::MachineParams> machine;
    if ((heartbeat_ms == 0.0 && !status) || job) machine = exc::load_machine_params(machine_path);
    if (heartbeat_ms == 0.0 && !status) heartbeat_period_s = machine->operator_link.heartbeat_period;
    const auto heartbeat_ns = static_cast<std::int64_t>(std::llround(heartbeat_period_s * 1e9));
    Counters counters{alive_counter, 0, 0};
    if (!counter_file.empty())
      if (const std::optional<Counters> c = read_counter_file(counter_file)) counters = *c;
    exc::JobDefinition definition;
    if (job) {
      try {
        definition = exc::load_job_file(job_file, *machine);
      } catch (const exc::ConfigError& e) {
        std::cerr << "excavator_operator: --job " << e.what() << "\n";
        return 2;
      }
      if (job_slot != 0) definition.slot = static_cast<std::uint8_t>(job_slot);
    }
    const exc::protocol::Dbc dbc = exc::protocol::load_dbc(bus.dbc_path);
    const exc::protocol::MessageDef* status_def = dbc.find("CTRL_STATUS");
    const exc::protocol::MessageDef* ack_def = dbc.find("JOB_ACK");
    const exc::protocol::MessageDef* header_def = dbc.find("JOB_HEADER");
    if (!status_def || !ack_def || !header_def) throw std::runtime_error("the DBC has no CTRL_STATUS, JOB_ACK or JOB_HEADER");
    const exc::hal::BusSpec spec = exc::parse_bus_option(bus.bus);
    const auto port = exc::open_bus_port(spec, {status_def->id, ack_def->id}, "operator");
    exc::protocol::FrameCodec codec(dbc);
    exc::protocol::Frame f;
    // The job messages' codec counters to where the last invocation left them (frames encoded, not sent).
    for (int i = 0; i < counters.job_header; ++i) codec.encode(exc::job_header_of(exc::JobDefinition{}, 0), f);
    for (int i = 0; i < counters.job_points; ++i) codec.encode(exc::job_points_of(exc::JobDefinition{}, 0, 1), f);
    alive_counter = counters.op;

    using exc::protocol::OperatorRequest;
    const OperatorRequest what = arm ? OperatorRequest::kArm : disarm ? OperatorRequest::kDisarm : OperatorRequest::kEstop;
    exc::protocol::OperatorCmdMsg req;
    req.request = static_cast<std::uint8_t>(what);
    if (arm) {
      req.controller_select = controller.empty() ? 0 : static_cast<std::uint8_t>(exc::controller_kind_from_name(controller));
      req.contour_select = static_cast<std::uint8_t>(contour);
    }
    const exc::protocol::OperatorCmdMsg beat{};  // Request 0, selects 0 (keep the configured ones)
    // The codec numbers from 0: frames encoded and not sent bring it to the counter wanted.
    for (int i = 0; i < alive_counter; ++i) codec.encode(beat, f);
    int next_counter = alive_counter;
    unsigned requests_sent = 0;
    std::uint64_t heartbeats = 0, refused = 0;
    std::int64_t last_send = exc::hal::monotonic_ns();
    auto send = [&](const exc::protocol::OperatorCmdMsg& m) {
      if (!codec.encode(m, f)) throw std::runtime_error("cannot encode OPERATOR_CMD");
      const int counter = next_counter;
      next_counter = (next_counter + 1) % 15;
      last_send = exc::hal::monotonic_ns();  // a refused frame is not retried early: the next is due a period on
      const bool ok = port->send(f) == exc::hal::SendResult::kOk;
      const auto r = static_cast<OperatorRequest>(m.request);
      if (!ok) {
        if (refused++ == 0 || r != OperatorRequest::kNone)
          std::cout << "excavator_operator: the bus refused the " << request_name(r) << " (alive counter " << counter
                    << ")" << std::endl;
        return;
      }
      if (r == OperatorRequest::kNone) {
        ++heartbeats;
        return;
      }
      ++requests_sent;
      std::cout << "excavator_operator: sent " << request_name(r) << " (alive counter " << counter << ") on "
                << port->name() << std::endl;
    };
    // A request behind a heartbeat (the arm is then an edge). The statuses arriving in the gap wait in the port.
    auto send_request = [&] {
      send(beat);
      exc::hal::sleep_until_ns(exc::hal::monotonic_ns() + kEdgeGapNs);
      send(req);
    };
    auto heartbeat_if_due = [&] {
      if (exc::hal::monotonic_ns() - last_send >= heartbeat_ns) send(beat);
    };
    // Waits for frames until `until` or the next heartbeat, whichever is first (at most 5 ms).
    auto wait_some = [&](std::int64_t until) {
      const std::int64_t now = exc::hal::monotonic_ns();
      std::int64_t end = std::min(until, status ? until : last_send + heartbeat_ns);
      end = std::min(end, now + 5'000'000);
      const auto us = std::max<std::int64_t>(0, (end - now) / 1000);
      return port->wait_readable(std::chrono::microseconds(us));
    };
    auto save_counter = [&] {
      if (counter_file.empty()) return;
      std::ofstream out(counter_file, std::ios::trunc);
      out << next_counter << " " << counters.job_header << " " << counters.job_points << "\n";
      if (!out) throw std::runtime_error("--counter-file " + counter_file + ": cannot write");
    };

    std::optional<exc::protocol::CtrlStatusMsg> last;
    exc::protocol::Decoded d;
    // The job: a heartbeat (the operator is heard), the header, the points frames one per the
    // DBC's minimum gap, then the controller's answer (heartbeats meanwhile).
    auto send_job = [&]() -> bool {
      send(beat);
      const auto gap_ns = static_cast<std::int64_t>(std::llround(header_def->min_gap_ms * 1e6));
      const auto id = static_cast<std::uint8_t>(job_id);
      const std::vector<exc::protocol::Frame> job_frames = exc::encode_job(codec, definition, id);
      const std::size_t frames = job_frames.size();
      for (std::size_t i = 0; i < frames; ++i) {
        if (i > 0) exc::hal::sleep_until_ns(exc::hal::monotonic_ns() + gap_ns);
        int& counter = i == 0 ? counters.job_header : counters.job_points;
        counter = (counter + 1) % 256;
        if (port->send(job_frames[i]) != exc::hal::SendResult::kOk) {
          std::cout << "excavator_operator: the bus refused frame " << i << " of job " << job_id << std::endl;
          return false;
        }
        heartbeat_if_due();
      }
      std::cout << "excavator_operator: sent job " << job_id << " for slot " << int{definition.slot} << " ("
                << (definition.kind == exc::JobKind::kPath ? "path of " + std::to_string(definition.point_count) + " points"
                                                           : std::string("line"))
                << ", " << frames << (frames == 1 ? " frame) on " : " frames) on ") << port->name() << std::endl;
      const std::int64_t give_up = exc::hal::monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
      while (!g_stop && exc::hal::monotonic_ns() < give_up) {
        if (wait_some(give_up))
          while (port->receive(f))
            if (codec.decode(f, d) == exc::protocol::Reject::kNone && d.kind == exc::protocol::MessageKind::kJobAck &&
                d.job_ack.job_id == id) {
              std::cout << "excavator_operator: job " << job_id << " for slot " << int{d.job_ack.slot} << ": "
                        << exc::describe_job_ack(d.job_ack) << std::endl;
              return static_cast<exc::JobResult>(d.job_ack.result) == exc::JobResult::kAccepted;
            }
        heartbeat_if_due();
      }
      std::cout << "excavator_operator: no JOB_ACK for job " << job_id << " within " << timeout_s
                << " s (is the controller running?)" << std::endl;
      return false;
    };
    if (job && !send_job()) {
      save_counter();
      return 1;
    }
    if (request) send_request();
    const std::int64_t t0 = exc::hal::monotonic_ns();

    if (status || !wait_mode.empty()) {
      unsigned want = 0;
      for (unsigned m = 0; m < kModeCount; ++m)
        if (wait_mode == kModeNames[m]) want = m;
      const std::int64_t give_up = t0 + static_cast<std::int64_t>(timeout_s * 1e9);
      const auto retry_ns = static_cast<std::int64_t>(retry_ms * 1e6);
      std::int64_t last_ask = t0;
      bool done = false;
      while (!done && !g_stop && exc::hal::monotonic_ns() < give_up) {
        if (wait_some(give_up))
          while (!done && port->receive(f))
            if (codec.decode(f, d) == exc::protocol::Reject::kNone && d.kind == exc::protocol::MessageKind::kCtrlStatus) {
              last = d.ctrl_status;
              done = status || d.ctrl_status.mode == want;
            }
        if (done || status) continue;
        if (exc::hal::monotonic_ns() - last_ask >= retry_ns) {
          send_request();
          last_ask = exc::hal::monotonic_ns();
        } else {
          heartbeat_if_due();
        }
      }
      const double waited = static_cast<double>(exc::hal::monotonic_ns() - t0) * 1e-9;
      if (!last) {
        save_counter();
        std::cout << "excavator_operator: no CTRL_STATUS heard in " << waited << " s (is the controller running?)\n";
        return 1;
      }
      std::cout << "excavator_operator: controller " << describe(*last);
      if (!status) std::cout << "; " << requests_sent << " request(s) and " << heartbeats << " heartbeat(s) sent";
      std::cout << std::endl;
      if (status) return 0;
      if (!done) {
        save_counter();
        std::cout << "excavator_operator: the controller did not report mode " << wait_mode << " within " << timeout_s
                  << " s\n";
        return 1;
      }
    }

    if (hold) {
      const std::int64_t h0 = exc::hal::monotonic_ns();
      const std::int64_t end = hold_s > 0.0 ? h0 + static_cast<std::int64_t>(std::llround(hold_s * 1e9))
                                            : std::numeric_limits<std::int64_t>::max();
      std::cout << "excavator_operator: holding: a heartbeat every " << heartbeat_period_s * 1e3 << " ms ";
      if (hold_s > 0.0)
        std::cout << "for " << hold_s << " s" << std::endl;
      else
        std::cout << "until SIGINT/SIGTERM" << std::endl;
      if (!request) send(beat);
      std::optional<std::uint8_t> mode;
      if (last) mode = last->mode;
      while (!g_stop && exc::hal::monotonic_ns() < end) {
        if (wait_some(end))
          while (port->receive(f))
            if (codec.decode(f, d) == exc::protocol::Reject::kNone && d.kind == exc::protocol::MessageKind::kCtrlStatus) {
              last = d.ctrl_status;
              if (!mode || *mode != d.ctrl_status.mode) {
                mode = d.ctrl_status.mode;
                std::cout << "excavator_operator: controller " << describe(d.ctrl_status) << std::endl;
              }
            }
        heartbeat_if_due();
      }
      const double held = static_cast<double>(exc::hal::monotonic_ns() - h0) * 1e-9;
      std::cout << "excavator_operator: held " << held << " s" << (g_stop ? " (stopped by a signal)" : "") << ": "
                << heartbeats << " heartbeat(s) sent, " << refused << " refused by the bus; ";
      if (last)
        std::cout << "controller " << describe(*last) << std::endl;
      else
        std::cout << "no CTRL_STATUS heard" << std::endl;
    }
    save_counter();
    return refused ? 1 : 0;
  } catch (const exc::ConfigError& e) {
    std::cerr << "excavator_operator: --machine " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "excavator_operator: " << e.what() << "\n";
    return 2;
  }
}
