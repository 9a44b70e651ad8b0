#pragma once
// The VAL_ line of one signal of config/excavator.dbc: number -> name (the DBC reader does not
// keep value tables), for the tests that hold a firmware table against the DBC's.
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "protocol/dbc.hpp"

namespace exc::test {

inline std::map<int, std::string> dbc_value_table(const std::string& message, const std::string& signal,
                                                  const std::string& path = EXC_SOURCE_DIR "/config/excavator.dbc") {
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(path);
  const exc::protocol::MessageDef* m = dbc.find(message.c_str());
  if (!m) return {};
  std::ifstream in(path);
  const std::string head = "VAL_ " + std::to_string(m->id) + " " + signal + " ";
  std::map<int, std::string> values;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(head, 0) != 0) continue;
    static const std::regex kPair(R"((\d+)\s+\"([^\"]*)\")");
    for (std::sregex_iterator it(line.cbegin() + static_cast<std::ptrdiff_t>(head.size()), line.cend(), kPair), end;
         it != end; ++it)
      values[std::stoi((*it)[1])] = (*it)[2];
  }
  return values;
}

}  // namespace exc::test
