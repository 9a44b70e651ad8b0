#pragma once
// What canrecord, canplay and candiff share on the command line: --bus, --ids, interface names,
// stopping on SIGINT/SIGTERM, CLI11 errors as exit status 2. Header-only, start-up code.
#include <CLI/CLI.hpp>

#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "hal/bus_spec.hpp"
#include "protocol/candump_log.hpp"
#include "tools/common/cli_checks.hpp"  // EXC_CLI_PARSE

namespace exc::canlog {

inline volatile std::sig_atomic_t g_stop = 0;
inline void canlog_on_signal(int) { g_stop = 1; }

// No SA_RESTART: a blocking wait returns at once (the loops also wake every 100 ms to look).
inline void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = canlog_on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a closed pipe is a write error, reported, not a silent death
}

// "0x181,0x182" (hex as candump prints them, "0x" optional; repeatable, comma-separated).
inline void add_ids(std::set<std::uint32_t>& ids, const std::string& text, const std::string& option) {
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    std::string tok = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const std::string shown = tok;
    if (tok.size() > 2 && tok[0] == '0' && (tok[1] == 'x' || tok[1] == 'X')) tok = tok.substr(2);
    bool ok = !tok.empty() && tok.size() <= 8;
    std::uint32_t v = 0;
    for (char c : tok) {
      int d = -1;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
      if (d < 0) ok = false;
      else v = (v << 4) | static_cast<std::uint32_t>(d);
    }
    if (!ok || v > 0x1FFFFFFFu)
      throw std::invalid_argument(option + ": '" + shown + "' is not a CAN identifier (hex, e.g. 0x181 or 181)");
    ids.insert(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
}

inline std::set<std::uint32_t> parse_ids(const std::vector<std::string>& texts, const std::string& option) {
  std::set<std::uint32_t> ids;
  for (const auto& t : texts) add_ids(ids, t, option);
  return ids;
}

// CLI11 checks with readable messages ("--speed: 0 is not a positive number").
inline CLI::Validator number_check(bool allow_zero) {
  return CLI::Validator(
      [allow_zero](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v)) return text + " is not a number";
        if (v < 0 || (!allow_zero && v == 0)) return text + (allow_zero ? " is negative" : " is not a positive number");
        return {};
      },
      allow_zero ? "NUMBER >= 0" : "NUMBER > 0", allow_zero ? "non-negative" : "positive");
}
inline CLI::Validator non_negative() { return number_check(true); }
inline CLI::Validator positive() { return number_check(false); }

// Empty when the name can be a candump interface column (1..15 characters, no blanks).
inline std::string check_interface_name(const std::string& name) {
  if (name.empty() || name.size() > protocol::kInterfaceNameMax)
    return "'" + name + "': an interface name has 1..15 characters";
  for (char c : name)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7F)
      return "'" + name + "': an interface name has no blanks or control characters";
  return {};
}

inline hal::BusSpec parse_bus(const std::string& text, const std::string& option) {
  try {
    return hal::parse_bus_spec(text);
  } catch (const std::exception& e) {
    throw std::invalid_argument(option + ": " + e.what());
  }
}

// Every frame, data and error frames, CAN FD accepted: what a recorder or player needs.
inline std::unique_ptr<hal::CanPort> open_all_frames(const hal::BusSpec& spec, const std::string& node,
                                                     const std::string& option, int receive_buffer_bytes = 0) {
  hal::PortOptions po;
  po.node_name = node;
  po.receive_buffer_bytes = receive_buffer_bytes;
  try {
    return hal::open_port(spec, po);
  } catch (const std::exception& e) {
    throw std::invalid_argument(option + " " + spec.text + ": " + e.what());
  }
}

}  // namespace exc::canlog
