// dbc_probe DBC: what OUR reader made of any DBC file, and OUR generic signal access
// (protocol/dbc_signals.hpp) on frames given as JSON on stdin, printed as JSON for
// check_dbc_corpus.py, which compares both with canmatrix.
//   stdin  {"decode": [{"id": N, "extended": B, "data": "HEX"}],
//           "encode": [{"id": N, "extended": B, "size": N, "values": {"Sig": raw integer | float}}]}
//   stdout {"messages": [...], "decoded": [[{"name", "raw", "value", "label"}]], "encoded": ["HEX"]}
// An integer signal's "values" entry is its raw value; a float signal's is its IEEE value.
// Exit 1 with the reader's message on a refused DBC or bad input.
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "protocol/dbc.hpp"
#include "protocol/dbc_signals.hpp"

namespace {

using namespace exc::protocol;
using nlohmann::ordered_json;

const char* type_name(SignalType t) {
  return t == SignalType::kFloat32 ? "float" : t == SignalType::kFloat64 ? "double" : "integer";
}

ordered_json message_json(const MessageDef& m) {
  ordered_json signals = ordered_json::array();
  for (const SignalDef& s : m.signals) {
    ordered_json ranges = ordered_json::array(), values = ordered_json::object();
    for (const MuxRange& r : s.mux_ranges) ranges.push_back({r.lo, r.hi});
    for (const ValueLabel& l : s.values) values[std::to_string(l.value)] = l.label;
    signals.push_back({{"name", s.name}, {"start_bit", s.start_bit}, {"length", s.length},
                       {"little_endian", s.little_endian}, {"signed", s.is_signed}, {"type", type_name(s.type)},
                       {"factor", s.factor}, {"offset", s.offset}, {"min", s.min}, {"max", s.max}, {"unit", s.unit},
                       {"receivers", s.receivers}, {"multiplexor", s.is_multiplexor},
                       {"switch", s.multiplexed() ? ordered_json(m.signals[s.mux_switch].name) : ordered_json()},
                       {"ranges", s.multiplexed() ? ranges : ordered_json::array()}, {"values", values}});
  }
  return {{"name", m.name}, {"id", m.id}, {"extended", m.extended}, {"size", m.size}, {"fd", m.fd}, {"signals", signals}};
}

ordered_json number_json(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

std::vector<std::uint8_t> from_hex(const std::string& h) {
  if (h.size() % 2) throw std::runtime_error("odd hex length: " + h);
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i < h.size(); i += 2) out.push_back(static_cast<std::uint8_t>(std::stoul(h.substr(i, 2), nullptr, 16)));
  return out;
}

std::string to_hex(const std::vector<std::uint8_t>& d) {
  std::string s;
  char b[4];
  for (std::uint8_t x : d) {
    std::snprintf(b, sizeof b, "%02x", x);
    s += b;
  }
  return s;
}

const MessageDef& message(const Dbc& dbc, const nlohmann::json& j) {
  const MessageDef* m = dbc.find_id(j.at("id").get<std::uint32_t>(), j.at("extended").get<bool>());
  if (m == nullptr) throw std::runtime_error("no message with id " + j.at("id").dump());
  return *m;
}

ordered_json decode_json(const Dbc& dbc, const nlohmann::json& j) {
  const std::vector<std::uint8_t> data = from_hex(j.at("data").get<std::string>());
  ordered_json out = ordered_json::array();
  for (const DecodedSignal& d : decode_message(message(dbc, j), data)) {
    ordered_json raw = d.raw.is_float ? number_json(d.raw.f) : d.raw.is_signed ? ordered_json(d.raw.i) : ordered_json(d.raw.u);
    out.push_back({{"name", d.sig->name}, {"raw", raw}, {"value", number_json(d.value)},
                   {"label", d.label ? ordered_json(d.label) : ordered_json()}});
  }
  return out;
}

std::string encode_hex(const Dbc& dbc, const nlohmann::json& j) {
  const MessageDef& m = message(dbc, j);
  std::vector<std::uint8_t> data(j.at("size").get<std::size_t>(), 0);
  for (const auto& [name, v] : j.at("values").items()) {
    const SignalDef* s = m.find(name);
    if (s == nullptr || !signal_fits(*s, data.size())) throw std::runtime_error("no signal " + name + " in " + m.name);
    std::uint64_t bits = 0;
    if (s->type != SignalType::kInteger) {
      SignalDef unscaled = *s;  // the IEEE value itself, not a physical one
      unscaled.factor = 1;
      unscaled.offset = 0;
      if (!bits_of_physical(unscaled, v.get<double>(), bits)) throw std::runtime_error("NaN for " + name);
    } else {
      bits = v.is_number_unsigned() ? v.get<std::uint64_t>() : static_cast<std::uint64_t>(v.get<std::int64_t>());
    }
    put_signal_bits(*s, data, bits);
  }
  return to_hex(data);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string usage = "usage: dbc_probe DBC < requests.json (a test helper of check_dbc_corpus.py)\n";
  if (argc == 2 && (std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h")) {
    std::fputs(usage.c_str(), stdout);
    return 0;
  }
  if (argc != 2) {
    std::fputs(usage.c_str(), stderr);
    return 2;
  }
  try {
    const Dbc dbc = load_dbc(argv[1]);
    const nlohmann::json req = nlohmann::json::parse(std::cin);
    ordered_json out;
    out["messages"] = ordered_json::array();
    for (const MessageDef& m : dbc.messages) out["messages"].push_back(message_json(m));
    out["value_tables"] = ordered_json::object();
    for (const ValueTable& t : dbc.value_tables) {
      ordered_json v = ordered_json::object();
      for (const ValueLabel& l : t.values) v[std::to_string(l.value)] = l.label;
      out["value_tables"][t.name] = v;
    }
    out["decoded"] = ordered_json::array();
    for (const auto& j : req.value("decode", nlohmann::json::array())) out["decoded"].push_back(decode_json(dbc, j));
    out["encoded"] = ordered_json::array();
    for (const auto& j : req.value("encode", nlohmann::json::array())) out["encoded"].push_back(encode_hex(dbc, j));
    std::printf("%s\n", out.dump().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dbc_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
