// What the fuzz targets found (docs/fuzzing.md), as plain unit tests on the plain libraries: each
// input that crashed now gives the documented error, and the fixes refuse nothing they should
// not. The crashing inputs themselves stay in the corpora (tests/fuzz/corpus_*/regress_*), which
// fuzz_*_corpus replay under the sanitizers.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "protocol/dbc.hpp"
#include "protocol/frame_codec.hpp"
#include "machine_params/machine_params_toml.hpp"
#include "sim/scenario/scenario.hpp"
#include "machine_params/toml_reader.hpp"

namespace {

using exc::ConfigError;
using exc::protocol::DbcError;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string error_of_machine(const std::string& text) {
  try {
    (void)exc::parse_machine_params(text, "m.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return {};
}

// A DBC of one message with the codec's messages all missing: enough for parse_dbc.
std::string one_message_dbc(const std::string& attributes) {
  return "VERSION \"\"\nBU_: A\nBO_ 1 M: 8 A\n SG_ S : 0|8@1+ (1,0) [0|255] \"\" A\n" + attributes;
}

// protocol/dbc.cpp: VFrameFormat defined as INT or FLOAT may hold any number; static_cast<int>
// of 1e300 was undefined (UBSan float-cast-overflow), 14.5 was taken as 14 (CAN FD).
TEST(FuzzFindings, VFrameFormatThatIsNoEnumIndexIsRefused) {
  for (const char* value : {"1e300", "-1e300", "14.5", "-1", "16"}) {
    SCOPED_TRACE(value);
    const std::string text =
        one_message_dbc(std::string("BA_DEF_ BO_ \"VFrameFormat\" FLOAT 0 0;\nBA_ \"VFrameFormat\" BO_ 1 ") + value + ";\n");
    try {
      (void)exc::protocol::parse_dbc(text, "f.dbc");
      ADD_FAILURE() << "accepted";
    } catch (const DbcError& e) {
      EXPECT_EQ(e.line(), 3u) << e.what();
      EXPECT_NE(std::string(e.what()).find("VFrameFormat -1 (" + std::string(value) + ") not supported"), std::string::npos)
          << e.what();
    }
  }
  // An INT index that is one still works.
  const auto dbc = exc::protocol::parse_dbc(
      one_message_dbc("BA_DEF_ BO_ \"VFrameFormat\" INT 0 0;\nBA_ \"VFrameFormat\" BO_ 1 14;\n"), "f.dbc");
  EXPECT_TRUE(dbc.messages.at(0).fd);
}

// protocol/frame_codec.cpp, set_raw_range: a signal range far beyond its bit field converted a
// double beyond int64 to an integer (undefined); now the codec refuses the DBC. And a factor so
// small that [min, max] in raw steps is infinite left every raw value in range; refused too.
TEST(FuzzFindings, CodecRefusesRangesBeyondTheFieldAndRawScalesThatOverflow) {
  const std::string project = slurp(EXC_SOURCE_DIR "/config/excavator.dbc");
  ASSERT_FALSE(project.empty());
  const std::string cycle = "SG_ Cycle : 16|32@1+ (1,0) [0|4294967295]";
  ASSERT_NE(project.find(cycle), std::string::npos);
  struct Case {
    const char* what;
    const char* signal;
    const char* message;
  };
  const Case cases[] = {
      {"range above the field", "SG_ Cycle : 16|32@1+ (1,0) [1e25|1e26]", "no raw value of the bit field lies in [min, max]"},
      {"range below the field", "SG_ Cycle : 16|32@1- (1,0) [-1e26|-1e25]", "no raw value of the bit field lies in [min, max]"},
      {"factor too small", "SG_ Cycle : 16|32@1- (2.5e-323,1) [-1000|1000]", "overflows a double"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    std::string text = project;
    text.replace(text.find(cycle), cycle.size(), c.signal);
    const auto dbc = exc::protocol::parse_dbc(text, "v.dbc");  // the reader takes it
    try {
      exc::protocol::FrameCodec codec(dbc);
      ADD_FAILURE() << "bound";
    } catch (const DbcError& e) {
      EXPECT_NE(std::string(e.what()).find("SYNC.Cycle"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    }
  }
}

// toml++ 3.3.0 reaches __builtin_unreachable on some non-ASCII characters (marzer/tomlplusplus
// #190, #295): both readers now refuse them before toml++ sees them, naming the line.
TEST(FuzzFindings, TomlReadersRefuseTheCharactersTomlPlusPlusMishandles) {
  const exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  const char* const inputs[] = {
      "[r \xC3\xA9]\n",                     // U+00E9 in a table header (the first find)
      "a = 1\ncom_mm = [84B\"9\xD2\x83]\n",  // U+0483 inside a bare value, after a quote
      "s = \"\"\"\\\n\xC2\xA7\"\"\"\n",     // U+00A7 after a line-ending backslash (tomlplusplus#190)
      "\xCC\xAA",                           // U+032A alone (tomlplusplus#295)
      "x = \"\"\"\\\n  # \\  \xE3\x81\x82\n\"\"\"\n",  // U+3042 after a backslash on a '#' line in a string
      "x = \"\"\"\\\n  # s = \"\"\"\xC3\xA9\n",          // U+00E9 after a string closed on a '#' line (fuzz_scenario)
      "x = '''\n# '''\xC3\xA9\n",                        // the same after a literal one
      "x = \"\"\"\n# \xC3\xA9\n\"\"\"\n",                // U+00E9 in a multi-line string, on a '#' line
      "k = \"a\\\"#\"\xC3\xA9\n",                        // an escaped quote does not end the string
  };
  for (const char* in : inputs) {
    SCOPED_TRACE(in);
    const std::string bad = exc::toml_unsafe_text(in);
    EXPECT_NE(bad.find("TOML syntax error at line "), std::string::npos) << bad;
    EXPECT_NE(error_of_machine(in).find(bad), std::string::npos);
    try {
      (void)exc::parse_scenario(in, "s.toml", machine);
      ADD_FAILURE() << "loaded";
    } catch (const ConfigError& e) {
      ASSERT_EQ(e.problems().size(), 1u);
      EXPECT_EQ(e.problems()[0], bad);
    }
  }
  EXPECT_NE(exc::toml_unsafe_text("a = 1\nb = 2\nc = \"\xC2\xB0\"\n").find("line 3: character U+00B0"), std::string::npos);
}

// toml++ 3.3.0 asserts that a table header's name starts with a key character or a quote, and
// that a value is not cut short (the g++ corpus replays, toml++ built in at Debug, aborted on
// "[   # source..." and on a mutated scenario). As the programs ship it (assertions off, and
// TOML_ASSUME a no-op under GCC) the parser reports the error itself: refused, naming the line.
// The guard above cannot take these on: a line "[" or "[ # note" is also valid inside a
// multi-line array (toml++'s own formatter writes nested arrays so).
TEST(FuzzFindings, TableHeadersTomlPlusPlusAssertsOnAreRefusedNamingTheLine) {
  const exc::MachineParams machine = exc::load_machine_params(exc::default_machine_params_path());
  for (const char* in : {"[   # comment\na = 1\n", "a = 1\n[\n", "[=]\n", "  [[ #x]]\n"}) {
    SCOPED_TRACE(in);
    EXPECT_EQ(exc::toml_unsafe_text(in), "");
    EXPECT_NE(error_of_machine(in).find("TOML syntax error at line "), std::string::npos) << error_of_machine(in);
    EXPECT_THROW((void)exc::parse_scenario(in, "s.toml", machine), ConfigError);
  }
  EXPECT_EQ(exc::toml_unsafe_text("a = [\n  [\n    1, 2],\n  [ # note\n    3],\n]\n"), "");
  EXPECT_EQ(error_of_machine("a = [\n  [\n    1, 2],\n  [ # note\n    3],\n]\n").find("syntax"), std::string::npos);
}

TEST(FuzzFindings, TheGuardKeepsCommentLinesAndCharactersTomlPlusPlusHandles) {
  const std::string machine = slurp(exc::default_machine_params_path());
  ASSERT_FALSE(machine.empty());
  // Comment lines may say anything; characters outside the mishandled blocks pass anywhere.
  const std::string with_comments = "\xEF\xBB\xBF# 45\xC2\xB0, 3 \xC2\xB5m, \xC3\xA9\n  # \xCE\xB1 \xCE\xB2\n" + machine +
                                    "# \xE2\x86\x92 \xE4\xB8\xAD\n";
  EXPECT_EQ(exc::toml_unsafe_text(with_comments), "");
  EXPECT_EQ(error_of_machine(with_comments), "");
  EXPECT_EQ(exc::toml_unsafe_text("s = \"\xE4\xB8\xAD \xE2\x86\x92 \xC2\xA0\"\n"), "");  // U+4E2D, U+2192, U+00A0
  // A comment after a value, and '#' in strings that closed before the comment.
  for (const char* in : {"a = 1 # 45\xC2\xB0\n", "a = \"x#\" # \xC3\xA9\n", "a = '#' # \xC3\xA9\n",
                         "a = \"\"\"\n#\"\"\" # \xC3\xA9\n", "a = \"\\\\\" # \xC3\xA9\n", "a = '''#''''' # \xC3\xA9\n"}) {
    SCOPED_TRACE(in);
    EXPECT_EQ(exc::toml_unsafe_text(in), "");
    EXPECT_EQ(error_of_machine(in).find("character U+"), std::string::npos) << error_of_machine(in);
  }
  EXPECT_EQ(exc::toml_unsafe_text(machine), "");
}

}  // namespace
