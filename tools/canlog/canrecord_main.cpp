// canrecord: records every frame on a bus (SocketCAN or the userspace UDP bus) into a candump -L
// log and/or a pcap file, until SIGINT/SIGTERM, --duration or --count; a summary at exit.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "protocol/candump_log.hpp"
#include "hal/bus_spec.hpp"
#include "hal/can_port.hpp"
#include "tools/canlog/cli_util.hpp"
#include "protocol/pcap_writer.hpp"
#include "hal/rt_clock.hpp"

namespace {

using exc::canlog::g_stop;

constexpr std::int64_t kWaitSliceNs = 100'000'000;  // longest wait before looking at the stop flag
constexpr std::int64_t kFlushEveryNs = 250'000'000;  // a reader of the file (tail -f) is this far behind at most
constexpr int kBatch = 4096;  // frames taken per wake-up before the flags are looked at again

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "canrecord: records every frame on a CAN bus, data and error frames, CAN FD included, into can-utils'\n"
      "candump -L format (what candump -L writes and canplayer reads) and/or a pcap file (link type\n"
      "SocketCAN, for Wireshark). On the userspace UDP bus it joins the hub as one more node (start it\n"
      "after the hub, or within a second of it: it re-joins every second until the hub answers).\n"
      "Stops on SIGINT/SIGTERM, --duration or --count, flushing everything, and prints a summary on\n"
      "stderr: frames written, error frames, frames lost before they were read (rx drops reported by the\n"
      "port), frames a writer refused. Exit status: 0 nothing lost; 1 frames were lost or refused (the\n"
      "summary says how many); 2 bad options, a bus or file that cannot be opened, or a write error."};
  std::string bus_text = "auto", output, pcap, interface_name;
  double duration = 0, progress = 10;
  std::uint64_t count = 0;
  int rcvbuf_bytes = 16 << 20;  // seconds of this bus (the kernel counts each frame's whole buffer): a stalled recorder loses nothing
  app.add_option("-b,--bus", bus_text,
                 "CAN bus: socketcan:<interface>, udp[:<host>:<port>] (the userspace bus, hub default\n"
                 "127.0.0.1:29536) or auto (vcan0 when the kernel has it, else udp)")
      ->capture_default_str();
  app.add_option("-o,--output", output, "candump -L log to write (\"-\": standard output)");
  app.add_option("--pcap", pcap, "pcap file to write (LINKTYPE_CAN_SOCKETCAN)");
  app.add_option("--interface-name", interface_name,
                 "Interface column of the log (default: the SocketCAN interface's name; udp0 on the UDP bus)")
      ->check(CLI::Validator([](std::string& s) { return exc::canlog::check_interface_name(s); }, "NAME", "name"));
  app.add_option("--duration", duration, "Stop after this many seconds (0: until SIGINT/SIGTERM)")
      ->check(exc::canlog::non_negative())
      ->capture_default_str();
  app.add_option("--count", count, "Stop after this many frames (0: no limit)")
      ->check(CLI::NonNegativeNumber)  // "-1" would otherwise wrap to 2^64 - 1
      ->capture_default_str();
  app.add_option("--rcvbuf-bytes", rcvbuf_bytes,
                 "The socket's receive buffer (as candump -r; beyond net.core.rmem_max as root only)")
      ->check(CLI::Range(4096, 1 << 30))
      ->capture_default_str();
  app.add_option("--progress", progress, "A progress line on stderr every this many seconds (0: none)")
      ->check(exc::canlog::non_negative())
      ->capture_default_str();
  EXC_CLI_PARSE(app, argc, argv);
  if (output.empty() && pcap.empty()) {
    std::cerr << "canrecord: give -o FILE (candump -L; \"-\" for stdout) and/or --pcap FILE\n";
    return 2;
  }

  exc::canlog::install_stop_handlers();
  std::unique_ptr<exc::protocol::CandumpWriter> log;
  std::unique_ptr<exc::protocol::PcapWriter> cap;
  std::unique_ptr<exc::hal::CanPort> port;
  std::string ifname;
  try {
    const exc::hal::BusSpec spec = exc::canlog::parse_bus(bus_text, "--bus");
    port = exc::canlog::open_all_frames(spec, "canrecord", "--bus", rcvbuf_bytes);
    ifname = interface_name.empty() ? exc::hal::log_interface_name(port->name()) : interface_name;
    if (!output.empty()) log = std::make_unique<exc::protocol::CandumpWriter>(output);
    if (!pcap.empty()) cap = std::make_unique<exc::protocol::PcapWriter>(pcap);
    std::cerr << "canrecord: recording " << port->name();
    if (bus_text == "auto") std::cerr << " (" << exc::hal::describe_auto_choice() << ")";
    std::cerr << " as interface " << ifname << " to " << (log ? (output == "-" ? "<stdout>" : output) : "")
              << (log && cap ? " and " : "") << (cap ? pcap : "") << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "canrecord: " << e.what() << "\n";
    return 2;
  }

  const std::int64_t t0 = exc::hal::monotonic_ns();
  const std::optional<std::int64_t> end =
      duration > 0 ? std::optional<std::int64_t>(t0 + static_cast<std::int64_t>(duration * 1e9)) : std::nullopt;
  std::uint64_t frames = 0, error_frames = 0;
  std::int64_t last_flush = t0, next_progress = t0 + static_cast<std::int64_t>(progress * 1e9);
  std::string failure;
  const auto& ps = port->stats();
  auto flush = [&] {
    if (log) log->flush();
    if (cap) cap->flush();
  };
  try {
    exc::protocol::Frame f;
    auto take = [&] {
      if (f.timestamp_ns == 0) f.timestamp_ns = exc::hal::realtime_ns();  // a back-end without stamps
      if (f.error()) ++error_frames;
      if (log) log->write(f, ifname);
      if (cap) cap->write(f);
      ++frames;
    };
    bool done = false;
    while (!g_stop && !done) {
      std::int64_t now = exc::hal::monotonic_ns();
      if (end && now >= *end) break;
      const std::int64_t slice = end ? std::min(kWaitSliceNs, *end - now) : kWaitSliceNs;
      if (port->wait_readable(std::chrono::nanoseconds(slice))) {
        for (int i = 0; i < kBatch && !done && port->receive(f); ++i) {
          take();
          done = count != 0 && frames >= count;
        }
      }
      now = exc::hal::monotonic_ns();
      if (now - last_flush >= kFlushEveryNs) {
        flush();
        last_flush = now;
      }
      if (progress > 0 && now >= next_progress) {
        std::fprintf(stderr, "canrecord: %.1f s, %llu frames, rx drops %llu\n", static_cast<double>(now - t0) * 1e-9,
                     static_cast<unsigned long long>(frames), static_cast<unsigned long long>(ps.rx_drops));
        next_progress += static_cast<std::int64_t>(progress * 1e9);
      }
    }
    // Frames already queued when the stop came are part of the recording (bounded: a busy bus
    // would keep this going for ever).
    for (int i = 0; i < 16 * kBatch && !done && port->receive(f); ++i) {
      take();
      done = count != 0 && frames >= count;
    }
    flush();
  } catch (const std::exception& e) {
    failure = e.what();
  }

  const double secs = static_cast<double>(exc::hal::monotonic_ns() - t0) * 1e-9;
  const std::uint64_t refused_log = log ? log->refused() : 0, refused_cap = cap ? cap->refused() : 0;
  std::fprintf(stderr, "canrecord: %llu frames in %.2f s from %s (%llu data, %llu error frames)",
               static_cast<unsigned long long>(frames), secs, port->name().c_str(),
               static_cast<unsigned long long>(frames - error_frames), static_cast<unsigned long long>(error_frames));
  if (log)
    std::fprintf(stderr, "; %zu lines to %s", log->written(), output == "-" ? "<stdout>" : output.c_str());
  if (cap) std::fprintf(stderr, "; %zu packets to %s", cap->written(), pcap.c_str());
  std::fprintf(stderr, "\ncanrecord: lost before they were read (port rx drops) %llu, malformed %llu; refused by the writer: "
                       "candump %llu, pcap %llu\n",
               static_cast<unsigned long long>(ps.rx_drops), static_cast<unsigned long long>(ps.rx_malformed),
               static_cast<unsigned long long>(refused_log), static_cast<unsigned long long>(refused_cap));
  if (!failure.empty()) {
    std::cerr << "canrecord: error: " << failure << "\n";
    return 2;
  }
  if (ps.rx_drops || ps.rx_malformed || refused_log || refused_cap) {
    std::cerr << "canrecord: WARNING: the recording is incomplete (see the counts above)\n";
    return 1;
  }
  return 0;
}
