// The controller-kind table (firmware/node/controller_kind.hpp) against the DBC: every
// controller's number and name is the one the bus's value tables give it, and the signals'
// ranges end at the table's last number, so a controller added on one side only fails here.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "firmware/node/controller_kind.hpp"
#include "protocol/dbc.hpp"
#include "tests/support/dbc_value_table.hpp"

namespace {

const std::string kDbc = EXC_SOURCE_DIR "/config/excavator.dbc";

std::map<int, std::string> value_table(const std::string& message, const std::string& signal) {
  return exc::test::dbc_value_table(message, signal, kDbc);
}

void expect_table_matches(const std::string& message, const std::string& signal, const std::string& zero_name) {
  SCOPED_TRACE(message + "." + signal);
  const auto values = value_table(message, signal);
  ASSERT_FALSE(values.empty()) << "no VAL_ line";
  EXPECT_EQ(values.size(), exc::kControllerKinds.size() + 1);  // the controllers and 0
  ASSERT_TRUE(values.count(0));
  EXPECT_EQ(values.at(0), zero_name);
  int max_wire = 0;
  for (const auto& k : exc::kControllerKinds) {
    ASSERT_TRUE(values.count(k.wire)) << k.name << " (" << int(k.wire) << ") is not in the DBC";
    EXPECT_EQ(values.at(k.wire), k.name);
    max_wire = std::max(max_wire, int(k.wire));
  }
  const exc::protocol::Dbc dbc = exc::protocol::load_dbc(kDbc);
  const exc::protocol::SignalDef* s = dbc.find(message.c_str())->find(signal.c_str());
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->min, 0.0);
  EXPECT_EQ(s->max, static_cast<double>(max_wire));
}

TEST(ControllerKindTable, AgreesWithTheOperatorsControllerSelect) {
  expect_table_matches("OPERATOR_CMD", "ControllerSelect", "configured");
}

TEST(ControllerKindTable, AgreesWithTheStatusControllerKind) {
  expect_table_matches("CTRL_STATUS", "ControllerKind", "none");
}

TEST(ControllerKindTable, NamesAndPresetsRoundTrip) {
  for (const auto& k : exc::kControllerKinds) {
    EXPECT_EQ(exc::controller_kind_from_name(k.name), k.kind);
    EXPECT_EQ(exc::controller_kind_name(k.kind), k.name);
    if (k.preset) {
      EXPECT_EQ(exc::preset_name(*k.preset), k.name);
    }
  }
  EXPECT_EQ(exc::controller_kind_from_name("pid"), exc::ControllerKind::kNone);
  EXPECT_EQ(exc::controller_kind_name(exc::ControllerKind::kNone), "none");
  EXPECT_FALSE(exc::controller_kind_preset(exc::ControllerKind::kJointPd));
  EXPECT_EQ(exc::controller_kind_list(), "joint_pd, proposed, smoc, esoc");
}

}  // namespace
