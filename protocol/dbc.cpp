// DBC reader: a small lexer (identifiers, numbers, strings, punctuation, each with its line) and
// a recursive-descent parser over the DBC statements. What refers to a message by id (BA_, VAL_,
// SIG_VALTYPE_, SG_MUL_VAL_) is resolved once the file is read. Start-up code only.
#include "protocol/dbc.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unordered_set>

#include "protocol/can_frame.hpp"
#include "protocol/dbc_signals.hpp"

namespace exc::protocol {

namespace {

std::string format_error(const std::string& source, std::size_t line, const std::string& message) {
  if (line == 0) return source + ": " + message;
  return source + ":" + std::to_string(line) + ": " + message;
}

// ---------------------------------------------------------------------------------------------
// Lexer

enum class Tok : std::uint8_t { kIdent, kNumber, kString, kPunct, kEnd };

struct Token {
  Tok kind = Tok::kEnd;
  std::string text;
  std::size_t line = 0;
  bool col0 = false;  // starts in the first column (statement keywords do; NS_ entries, SG_ do not)
};

bool is_ident_start(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

std::vector<Token> lex(std::string_view s, const std::string& source) {
  std::vector<Token> out;
  std::size_t i = 0, line = 1, line_start = 0;
  const std::size_t n = s.size();
  while (i < n) {
    const char c = s[i];
    if (c == '\n') {
      ++line;
      ++i;
      line_start = i;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
      ++i;
      continue;
    }
    Token t;
    t.line = line;
    t.col0 = (i == line_start);
    if (c == '"') {
      // Strings may span lines (CM_); a backslash escapes the next character.
      const std::size_t start_line = line;
      ++i;
      bool closed = false;
      while (i < n) {
        const char d = s[i];
        if (d == '\\' && i + 1 < n) {
          t.text.push_back(s[i + 1]);
          if (s[i + 1] == '\n') { ++line; line_start = i + 2; }
          i += 2;
          continue;
        }
        if (d == '"') { closed = true; ++i; break; }
        if (d == '\n') { ++line; line_start = i + 1; }
        t.text.push_back(d);
        ++i;
      }
      if (!closed) throw DbcError(source, start_line, "unterminated string");
      t.kind = Tok::kString;
    } else if (is_ident_start(c)) {
      const std::size_t b = i;
      while (i < n && (is_ident_start(s[i]) || is_digit(s[i]))) ++i;
      t.kind = Tok::kIdent;
      t.text = std::string(s.substr(b, i - b));
    } else if (is_digit(c) || ((c == '-' || c == '+' || c == '.') && i + 1 < n &&
                               (is_digit(s[i + 1]) || (s[i + 1] == '.' && i + 2 < n && is_digit(s[i + 2]))))) {
      // A sign belongs to the number only when a digit follows ("@1-" and "@1+" stay punctuation).
      const std::size_t b = i;
      if (s[i] == '-' || s[i] == '+') ++i;
      while (i < n && is_digit(s[i])) ++i;
      if (i < n && s[i] == '.') {
        ++i;
        while (i < n && is_digit(s[i])) ++i;
      }
      if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        std::size_t j = i + 1;
        if (j < n && (s[j] == '+' || s[j] == '-')) ++j;
        if (j < n && is_digit(s[j])) {
          i = j;
          while (i < n && is_digit(s[i])) ++i;
        }
      }
      t.kind = Tok::kNumber;
      t.text = std::string(s.substr(b, i - b));
    } else {
      t.kind = Tok::kPunct;
      t.text = std::string(1, c);
      ++i;
    }
    out.push_back(std::move(t));
  }
  Token end;
  end.kind = Tok::kEnd;
  end.line = line;
  end.col0 = true;
  out.push_back(end);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Attributes

enum class ObjType : std::uint8_t { kNetwork, kNode, kMessage, kSignal, kEnvVar };
enum class ValType : std::uint8_t { kInt, kHex, kFloat, kString, kEnum };

const char* obj_name(ObjType o) {
  switch (o) {
    case ObjType::kNetwork: return "network";
    case ObjType::kNode: return "BU_";
    case ObjType::kMessage: return "BO_";
    case ObjType::kSignal: return "SG_";
    case ObjType::kEnvVar: return "EV_";
  }
  return "?";
}

struct AttrValue {
  bool is_string = false;
  std::string str;
  double num = 0;
};

struct AttrDef {
  std::string name;
  ObjType obj = ObjType::kNetwork;
  ValType type = ValType::kInt;
  double min = 0, max = 0;
  std::vector<std::string> labels;  // ENUM
  bool has_default = false;
  AttrValue def;
  std::size_t line = 0;
};

struct AttrAssign {
  const AttrDef* def = nullptr;
  ObjType obj = ObjType::kNetwork;
  std::uint32_t raw_id = 0;  // BO_ / SG_: the message id as written (bit 31 = extended)
  std::string target;        // BU_ / EV_ name, SG_ signal name
  AttrValue value;
  std::size_t line = 0;
};

// Keywords a statement may start with. Those not handled below are skipped to their ';'.
const std::unordered_set<std::string>& keywords() {
  static const std::unordered_set<std::string> k = {
      "VERSION", "NS_", "BS_", "BU_", "BO_", "SG_", "CM_", "BA_DEF_", "BA_DEF_DEF_", "BA_", "VAL_",
      "VAL_TABLE_", "BO_TX_BU_", "EV_", "ENVVAR_DATA_", "SGTYPE_", "SGTYPE_VAL_", "BA_DEF_SGTYPE_",
      "BA_SGTYPE_", "SIG_TYPE_REF_", "SIG_GROUP_", "SIG_VALTYPE_", "SIGTYPE_VALTYPE_", "BA_DEF_REL_",
      "BA_REL_", "BA_DEF_DEF_REL_", "BU_SG_REL_", "BU_EV_REL_", "BU_BO_REL_", "SG_MUL_VAL_",
      "CAT_DEF_", "CAT_", "FILTER", "NS_DESC_"};
  return k;
}

// Statements that carry nothing the frame map needs; they end with ';'.
const std::unordered_set<std::string>& skipped_statements() {
  static const std::unordered_set<std::string> k = {
      "BO_TX_BU_", "EV_", "ENVVAR_DATA_", "SGTYPE_", "SGTYPE_VAL_",
      "BA_DEF_SGTYPE_", "BA_SGTYPE_", "SIG_TYPE_REF_", "SIG_GROUP_", "BA_DEF_REL_", "BA_REL_",
      "BA_DEF_DEF_REL_", "BU_SG_REL_", "BU_EV_REL_", "BU_BO_REL_", "CAT_DEF_", "CAT_", "FILTER"};
  return k;
}

// The attributes the reader interprets (finish()).
bool interpreted(const std::string& attribute) {
  static const std::unordered_set<std::string> k = {"Baudrate", "BaudrateCANFD", "GenMsgCycleTime", "GenMsgSendType",
                                                    "GenMsgDelayTime", "CANFD_BRS", "VFrameFormat", "E2E_DataID",
                                                    "E2E_Profile"};
  return k.count(attribute) != 0;
}

// Vector's placeholder node and the pseudo message that holds unassigned signals.
constexpr std::string_view kNoNode = "Vector__XXX";
constexpr std::string_view kIndependentSignals = "VECTOR__INDEPENDENT_SIG_MSG";

// A message id as a DBC writes it, normalised: bit 31 for an extended id, whether the file set
// it or the id is over 11 bits. BO_ and the statements that refer to a message agree on it.
std::uint32_t message_key(std::uint64_t written) {
  const auto id = static_cast<std::uint32_t>(written & 0x7FFFFFFFull);
  return ((written & 0x80000000ull) != 0 || id > 0x7FF) ? id | 0x80000000u : id;
}
std::uint32_t message_key(const MessageDef& m) { return m.id | (m.extended ? 0x80000000u : 0u); }

// ---------------------------------------------------------------------------------------------
// Parser

// A statement that names a message's signal (VAL_, SIG_VALTYPE_, SG_MUL_VAL_), resolved once
// the file is read.
struct Pending {
  std::size_t line = 0;
  std::uint32_t key = 0;  // message_key
  std::string signal, switch_name;
  SignalType type = SignalType::kInteger;
  std::vector<ValueLabel> values;
  std::vector<MuxRange> ranges;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : source_(source), toks_(lex(text, source)) {}

  Dbc run() {
    dbc_.source = source_;
    while (peek().kind != Tok::kEnd) statement();
    finish();
    return std::move(dbc_);
  }

 private:
  [[noreturn]] void fail(std::size_t line, const std::string& msg) const { throw DbcError(source_, line, msg); }

  const Token& peek() const { return toks_[pos_]; }
  const Token& next() {
    const Token& t = toks_[pos_];
    if (t.kind != Tok::kEnd) ++pos_;
    return t;
  }
  static std::string describe(const Token& t) {
    switch (t.kind) {
      case Tok::kEnd: return "end of file";
      case Tok::kString: return "string \"" + t.text + "\"";
      default: return "'" + t.text + "'";
    }
  }
  bool peek_punct(char c) const { return peek().kind == Tok::kPunct && peek().text[0] == c; }
  void expect_punct(char c, const char* what) {
    const Token& t = next();
    if (t.kind != Tok::kPunct || t.text[0] != c)
      fail(t.line, std::string("expected '") + c + "' " + what + ", found " + describe(t));
  }
  const Token& expect(Tok kind, const char* what) {
    const Token& t = next();
    if (t.kind != kind) fail(t.line, std::string("expected ") + what + ", found " + describe(t));
    return t;
  }
  double number(const char* what) {
    const Token& t = expect(Tok::kNumber, what);
    return to_double(t);
  }
  double to_double(const Token& t) const {
    double v = 0;
    const char* b = t.text.data();
    const char* e = b + t.text.size();
    if (*b == '+') ++b;  // from_chars does not take a leading '+'
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) fail(t.line, "bad number '" + t.text + "'");
    return v;
  }
  std::uint64_t unsigned_int(const char* what) {
    const Token& t = expect(Tok::kNumber, what);
    std::uint64_t v = 0;
    const auto r = std::from_chars(t.text.data(), t.text.data() + t.text.size(), v);
    if (r.ec != std::errc() || r.ptr != t.text.data() + t.text.size())
      fail(t.line, std::string("expected a non-negative integer ") + what + ", found '" + t.text + "'");
    return v;
  }
  std::uint32_t message_id() {
    const std::size_t line = peek().line;
    const std::uint64_t v = unsigned_int("message id");
    if (v > 0xFFFFFFFFull) fail(line, "message id " + std::to_string(v) + " does not fit 32 bits");
    return static_cast<std::uint32_t>(v);
  }
  // Skips to and over the ';' that ends the statement begun at `line`.
  void skip_statement(const std::string& kw, std::size_t line) {
    while (true) {
      const Token& t = next();
      if (t.kind == Tok::kEnd) fail(line, kw + " statement not terminated by ';'");
      if (t.kind == Tok::kPunct && t.text[0] == ';') return;
    }
  }
  bool at_keyword() const { return peek().kind == Tok::kIdent && keywords().count(peek().text) != 0; }

  void statement() {
    const Token& kw = next();
    if (kw.kind != Tok::kIdent) fail(kw.line, "expected a keyword, found " + describe(kw));
    const std::string& k = kw.text;
    const std::size_t line = kw.line;
    if (k == "VERSION") {
      dbc_.version = expect(Tok::kString, "VERSION string").text;
    } else if (k == "NS_") {
      expect_punct(':', "after NS_");
      // The new-symbols list: indented names up to the next statement in the first column.
      while (peek().kind != Tok::kEnd && !peek().col0) next();
    } else if (k == "BS_") {
      expect_punct(':', "after BS_");
      while (peek().kind != Tok::kEnd && !peek().col0) next();  // optional baudrate:BTR1,BTR2
    } else if (k == "BU_") {
      expect_punct(':', "after BU_");
      while (peek().kind == Tok::kIdent && !peek().col0 && !at_keyword()) {
        const Token& t = next();
        // A node listed twice is the same node (real files have it; the format does not forbid it).
        if (std::find(dbc_.nodes.begin(), dbc_.nodes.end(), t.text) == dbc_.nodes.end()) dbc_.nodes.push_back(t.text);
      }
    } else if (k == "BO_") {
      message(line);
    } else if (k == "SG_") {
      fail(line, "SG_ outside a BO_ message");
    } else if (k == "CM_") {
      skip_statement(k, line);  // comments: documentation only
    } else if (k == "BA_DEF_") {
      attribute_definition(line);
    } else if (k == "BA_DEF_DEF_") {
      attribute_default(line);
    } else if (k == "BA_") {
      attribute_assignment(line);
    } else if (k == "SIG_VALTYPE_") {
      signal_value_type(line);
    } else if (k == "SG_MUL_VAL_") {
      mux_values(line);
    } else if (k == "VAL_") {
      value_descriptions(line);
    } else if (k == "VAL_TABLE_") {
      value_table(line);
    } else if (skipped_statements().count(k) != 0) {
      skip_statement(k, line);
    } else {
      fail(line, "unknown keyword '" + k + "'");
    }
  }

  void message(std::size_t line) {
    const std::uint64_t raw_id = message_id();
    const Token& name = expect(Tok::kIdent, "message name");
    expect_punct(':', "after the message name");
    const std::uint64_t size = unsigned_int("message size");
    const Token& sender = expect(Tok::kIdent, "sender node");

    const bool skip = (name.text == kIndependentSignals);
    MessageDef m;
    m.line = line;
    m.name = name.text;
    m.sender = sender.text;
    m.extended = (raw_id & 0x80000000ull) != 0;
    const std::uint64_t id = raw_id & 0x7FFFFFFFull;
    if (!skip) {
      // An id over 11 bits without bit 31 can only be an extended one (some writers omit the bit).
      if (!m.extended && id > 0x7FF) m.extended = true;
      if (id > 0x1FFFFFFF) fail(line, "extended message id " + std::to_string(raw_id) + " exceeds 29 bits");
      if (size > 64) fail(line, "message size " + std::to_string(size) + " exceeds 64 bytes");
    }
    m.id = static_cast<std::uint32_t>(id);
    m.size = static_cast<std::uint8_t>(std::min<std::uint64_t>(size, 255));
    raw_ids_.push_back(message_key(raw_id));

    while (peek().kind == Tok::kIdent && peek().text == "SG_") signal(m);

    if (skip) {
      raw_ids_.pop_back();
      return;
    }
    for (const MessageDef& o : dbc_.messages) {
      if (o.name == m.name) fail(line, "duplicate message name '" + m.name + "' (first at line " + std::to_string(o.line) + ")");
      if (o.id == m.id && o.extended == m.extended)
        fail(line, "duplicate message id " + std::to_string(m.id) + " ('" + m.name + "' and '" + o.name + "' at line " +
                       std::to_string(o.line) + ")");
    }
    dbc_.messages.push_back(std::move(m));
  }

  // The multiplex indicator between a signal's name and its ':': M, mN or mNM.
  void mux_indicator(SignalDef& s, std::size_t line) {
    const Token& t = next();
    const std::string& x = t.text;
    bool ok = t.kind == Tok::kIdent && !x.empty();
    if (ok && x == "M") {
      s.is_multiplexor = true;
      return;
    }
    ok = ok && x[0] == 'm' && x.size() >= 2 && is_digit(x[1]);
    std::size_t i = 1;
    std::uint64_t v = 0;
    while (ok && i < x.size() && is_digit(x[i])) {
      ok = v <= (~std::uint64_t{0} - 9) / 10;
      v = v * 10 + static_cast<std::uint64_t>(x[i++] - '0');
    }
    if (ok && i < x.size()) {
      ok = x[i] == 'M' && i + 1 == x.size();
      s.is_multiplexor = true;
    }
    if (!ok) fail(line, "signal '" + s.name + "': multiplex indicator " + describe(t) + " is none of M, mN, mNM");
    s.mux_ranges.push_back({v, v});  // its switch is found when the message is complete
  }

  void signal(MessageDef& m) {
    const Token& kw = next();  // SG_
    const std::size_t line = kw.line;
    SignalDef s;
    s.line = line;
    s.name = expect(Tok::kIdent, "signal name").text;
    if (!peek_punct(':')) mux_indicator(s, line);
    expect_punct(':', "after the signal name and multiplex indicator");
    const std::uint64_t start = unsigned_int("start bit");
    expect_punct('|', "between start bit and length");
    const std::uint64_t length = unsigned_int("signal length");
    expect_punct('@', "before the byte order");
    const std::uint64_t order = unsigned_int("byte order");
    if (order != 0 && order != 1)
      fail(line, "signal '" + s.name + "': byte order @" + std::to_string(order) + " is neither 0 (Motorola) nor 1 (Intel)");
    s.little_endian = order == 1;
    const Token& sign = next();
    if (sign.kind != Tok::kPunct || (sign.text[0] != '+' && sign.text[0] != '-'))
      fail(line, "signal '" + s.name + "': expected '+' or '-' after the byte order, found " + describe(sign));
    s.is_signed = sign.text[0] == '-';
    expect_punct('(', "before factor,offset");
    s.factor = number("factor");
    expect_punct(',', "between factor and offset");
    s.offset = number("offset");
    expect_punct(')', "after factor,offset");
    expect_punct('[', "before min|max");
    s.min = number("minimum");
    expect_punct('|', "between minimum and maximum");
    s.max = number("maximum");
    expect_punct(']', "after min|max");
    s.unit = expect(Tok::kString, "unit string").text;
    s.receivers.push_back(expect(Tok::kIdent, "receiver node").text);
    while (peek_punct(',')) {
      next();
      s.receivers.push_back(expect(Tok::kIdent, "receiver node").text);
    }

    if (m.name == kIndependentSignals) return;  // unassigned signals: not part of any frame
    if (length < 1 || length > 64) fail(line, "signal '" + s.name + "': length " + std::to_string(length) + " not in 1..64");
    if (start >= 8u * 64u) fail(line, "signal '" + s.name + "': start bit " + std::to_string(start) + " beyond 64 bytes");
    s.start_bit = static_cast<std::uint16_t>(start);
    s.length = static_cast<std::uint8_t>(length);
    const BitSpan b = bit_span(s);
    if (b.last >= 8u * m.size)
      fail(line, "signal '" + s.name + "' (" + (s.little_endian ? "Intel" : "Motorola") + " bits " + std::to_string(b.first) +
                     ".." + std::to_string(b.last) + " of the payload) beyond the message's " + std::to_string(m.size) + " bytes");
    if (s.factor == 0) fail(line, "signal '" + s.name + "': factor 0");
    if (s.min > s.max) fail(line, "signal '" + s.name + "': minimum " + num_str(s.min) + " above maximum " + num_str(s.max));
    for (const SignalDef& o : m.signals)
      if (o.name == s.name) fail(line, "duplicate signal '" + s.name + "' in message '" + m.name + "'");
    m.signals.push_back(std::move(s));
  }

  static std::string num_str(double v) {
    std::ostringstream o;
    o.precision(17);
    o << v;
    return o.str();
  }

  AttrDef* find_def(const std::string& name) {
    for (AttrDef& d : defs_)
      if (d.name == name) return &d;
    return nullptr;
  }

  void attribute_definition(std::size_t line) {
    AttrDef d;
    d.line = line;
    if (peek().kind == Tok::kIdent) {
      const std::string& o = next().text;
      if (o == "BU_") d.obj = ObjType::kNode;
      else if (o == "BO_") d.obj = ObjType::kMessage;
      else if (o == "SG_") d.obj = ObjType::kSignal;
      else if (o == "EV_") d.obj = ObjType::kEnvVar;
      else fail(line, "BA_DEF_: unknown object type '" + o + "'");
    }
    d.name = expect(Tok::kString, "attribute name").text;
    const Token& type = expect(Tok::kIdent, "attribute type");
    if (type.text == "INT" || type.text == "HEX" || type.text == "FLOAT") {
      d.type = type.text == "INT" ? ValType::kInt : type.text == "HEX" ? ValType::kHex : ValType::kFloat;
      d.min = number("attribute minimum");
      d.max = number("attribute maximum");
    } else if (type.text == "STRING") {
      d.type = ValType::kString;
    } else if (type.text == "ENUM") {
      d.type = ValType::kEnum;
      d.labels.push_back(expect(Tok::kString, "enum value").text);
      while (peek_punct(',')) {
        next();
        d.labels.push_back(expect(Tok::kString, "enum value").text);
      }
    } else {
      fail(type.line, "BA_DEF_ \"" + d.name + "\": unknown attribute type '" + type.text + "'");
    }
    expect_punct(';', "at the end of BA_DEF_");
    if (find_def(d.name) != nullptr) fail(line, "attribute \"" + d.name + "\" defined twice");
    defs_.push_back(std::move(d));
  }

  AttrValue attribute_value(const char* what) {
    const Token& t = next();
    AttrValue v;
    if (t.kind == Tok::kString) {
      v.is_string = true;
      v.str = t.text;
    } else if (t.kind == Tok::kNumber) {
      v.num = to_double(t);
      v.str = t.text;
    } else {
      fail(t.line, std::string("expected a value ") + what + ", found " + describe(t));
    }
    return v;
  }

  // Checks a value against its definition; enum values become their index in `num`.
  AttrValue check_value(const AttrDef& d, AttrValue v, std::size_t line, bool is_default) {
    switch (d.type) {
      case ValType::kString:
        if (!v.is_string) fail(line, "attribute \"" + d.name + "\" is a STRING, got " + v.str);
        return v;
      case ValType::kEnum: {
        if (v.is_string) {
          const auto it = std::find(d.labels.begin(), d.labels.end(), v.str);
          if (it == d.labels.end()) fail(line, "attribute \"" + d.name + "\": \"" + v.str + "\" is not one of its enum values");
          v.num = static_cast<double>(it - d.labels.begin());
        } else if (v.num < 0 || v.num != std::floor(v.num) || v.num >= static_cast<double>(d.labels.size())) {
          fail(line, "attribute \"" + d.name + "\": enum index " + v.str + " not in 0.." + std::to_string(d.labels.size() - 1));
        }
        v.is_string = false;
        v.str = d.labels[static_cast<std::size_t>(v.num)];
        return v;
      }
      default: {
        if (v.is_string) {
          // Some writers quote numeric defaults.
          Token tok;
          tok.text = v.str;
          tok.line = line;
          if (v.str.empty()) fail(line, "attribute \"" + d.name + "\": empty value for a number");
          v.num = to_double(tok);
          v.is_string = false;
        }
        if (d.type != ValType::kFloat && v.num != std::floor(v.num))
          fail(line, "attribute \"" + d.name + "\": " + v.str + " is not an integer");
        // A definition with min == max == 0 means no limits. Only the attributes the bus uses are
        // held to theirs: writers put values outside the range of others (canmatrix does, of
        // GenSigStartValue), and nothing here acts on those.
        if (interpreted(d.name) && !(d.min == 0 && d.max == 0) && (v.num < d.min || v.num > d.max))
          fail(line, std::string("attribute \"") + d.name + "\"" + (is_default ? " default " : ": ") + v.str + " outside [" +
                         num_str(d.min) + ", " + num_str(d.max) + "]");
        return v;
      }
    }
  }

  void attribute_default(std::size_t line) {
    const std::string name = expect(Tok::kString, "attribute name").text;
    AttrValue v = attribute_value("for the default");
    expect_punct(';', "at the end of BA_DEF_DEF_");
    AttrDef* d = find_def(name);
    if (d == nullptr) fail(line, "BA_DEF_DEF_ for undefined attribute \"" + name + "\"");
    d->def = check_value(*d, std::move(v), line, true);
    d->has_default = true;
  }

  void attribute_assignment(std::size_t line) {
    AttrAssign a;
    a.line = line;
    const std::string name = expect(Tok::kString, "attribute name").text;
    const AttrDef* d = find_def(name);
    if (d == nullptr) fail(line, "BA_ for undefined attribute \"" + name + "\"");
    a.def = d;
    if (peek().kind == Tok::kIdent) {
      const std::string o = next().text;
      if (o == "BU_") {
        a.obj = ObjType::kNode;
        a.target = expect(Tok::kIdent, "node name").text;
      } else if (o == "BO_") {
        a.obj = ObjType::kMessage;
        a.raw_id = message_id();
      } else if (o == "SG_") {
        a.obj = ObjType::kSignal;
        a.raw_id = message_id();
        a.target = expect(Tok::kIdent, "signal name").text;
      } else if (o == "EV_") {
        a.obj = ObjType::kEnvVar;
        a.target = expect(Tok::kIdent, "environment variable name").text;
      } else {
        fail(line, "BA_ \"" + name + "\": unknown object type '" + o + "'");
      }
    }
    AttrValue v = attribute_value("for the attribute");
    expect_punct(';', "at the end of BA_");
    if (a.obj != d->obj)
      fail(line, "attribute \"" + name + "\" is defined for " + obj_name(d->obj) + ", assigned to " + obj_name(a.obj));
    if (a.obj == ObjType::kMessage || a.obj == ObjType::kSignal) {
      if (!known_message(a.raw_id))
        fail(line, "BA_ \"" + name + "\" for unknown message id " + std::to_string(a.raw_id & 0x7FFFFFFFu));
    }
    a.value = check_value(*d, std::move(v), line, false);
    assigns_.push_back(std::move(a));
  }

  // A signed integer (VAL_ values are raw values; a 64-bit unsigned one keeps its bits).
  std::int64_t integer(const char* what) {
    const Token& t = expect(Tok::kNumber, what);
    const char* b = t.text.data() + (t.text[0] == '+' ? 1 : 0);
    const char* e = t.text.data() + t.text.size();
    std::int64_t v = 0;
    if (auto r = std::from_chars(b, e, v); r.ec == std::errc() && r.ptr == e) return v;
    std::uint64_t u = 0;
    if (auto r = std::from_chars(b, e, u); r.ec == std::errc() && r.ptr == e) return static_cast<std::int64_t>(u);
    fail(t.line, std::string("expected an integer ") + what + ", found '" + t.text + "'");
  }

  // value "label" pairs up to the ';'.
  std::vector<ValueLabel> value_labels(const char* statement) {
    std::vector<ValueLabel> out;
    while (!peek_punct(';')) {
      if (peek().kind == Tok::kEnd) fail(peek().line, std::string(statement) + " statement not terminated by ';'");
      ValueLabel l;
      l.value = integer("value");
      l.label = expect(Tok::kString, "value label").text;
      out.push_back(std::move(l));
    }
    next();
    return out;
  }

  // VAL_ <message id> <signal> {value "label"} ; or VAL_ <environment variable> ... ;
  void value_descriptions(std::size_t line) {
    if (peek().kind == Tok::kIdent) {
      next();
      (void)value_labels("VAL_");  // an environment variable's: nothing on the bus
      return;
    }
    Pending p;
    p.line = line;
    p.key = message_key(message_id());
    p.signal = expect(Tok::kIdent, "signal name").text;
    p.values = value_labels("VAL_");
    val_.push_back(std::move(p));
  }

  void value_table(std::size_t line) {
    ValueTable t;
    t.name = expect(Tok::kIdent, "value table name").text;
    for (const ValueTable& o : dbc_.value_tables)
      if (o.name == t.name) fail(line, "value table '" + t.name + "' defined twice");
    t.values = value_labels("VAL_TABLE_");
    dbc_.value_tables.push_back(std::move(t));
  }

  // SIG_VALTYPE_ <message id> <signal> [:] <0 integer | 1 float | 2 double> ;
  void signal_value_type(std::size_t line) {
    Pending p;
    p.line = line;
    p.key = message_key(message_id());
    p.signal = expect(Tok::kIdent, "signal name").text;
    if (peek_punct(':')) next();
    const std::uint64_t t = unsigned_int("signal value type");
    if (t > 2) fail(line, "SIG_VALTYPE_ " + std::to_string(t) + " for '" + p.signal + "' is not 0 (integer), 1 (float) or 2 (double)");
    p.type = static_cast<SignalType>(t);
    expect_punct(';', "at the end of SIG_VALTYPE_");
    valtype_.push_back(std::move(p));
  }

  // The hi of "lo-hi": the lexer reads "3-5" as 3 and -5, and "3 - 5" as 3, '-' and 5.
  std::uint64_t range_end(std::uint64_t lo, std::size_t line) {
    std::uint64_t hi = 0;
    if (peek_punct('-')) {
      next();
      hi = unsigned_int("range end (lo-hi)");
    } else {
      const Token& t = expect(Tok::kNumber, "range end (lo-hi)");
      const char* e = t.text.data() + t.text.size();
      const auto r = std::from_chars(t.text.data() + 1, e, hi);
      if (t.text[0] != '-' || r.ec != std::errc() || r.ptr != e) fail(t.line, "expected lo-hi in SG_MUL_VAL_, found '" + t.text + "'");
    }
    if (hi < lo)
      fail(line, "SG_MUL_VAL_ range " + std::to_string(lo) + "-" + std::to_string(hi) + " is not lo-hi with lo <= hi");
    return hi;
  }

  // SG_MUL_VAL_ <message id> <signal> <switch> lo-hi {, lo-hi} ;
  void mux_values(std::size_t line) {
    Pending p;
    p.line = line;
    p.key = message_key(message_id());
    p.signal = expect(Tok::kIdent, "signal name").text;
    p.switch_name = expect(Tok::kIdent, "multiplexor signal name").text;
    while (true) {
      MuxRange r;
      r.lo = unsigned_int("range start");
      r.hi = range_end(r.lo, line);
      p.ranges.push_back(r);
      if (!peek_punct(',')) break;
      next();
    }
    expect_punct(';', "at the end of SG_MUL_VAL_");
    mulval_.push_back(std::move(p));
  }

  // A message id as a statement refers to it, made the key of a BO_ read so far: as written, or
  // (an id of 11 bits) with bit 31 toggled, since writers differ on it there. False if neither.
  bool known_message(std::uint32_t& id) const {
    const std::uint32_t key = message_key(id);
    const std::uint32_t other = key ^ 0x80000000u;
    if (std::find(raw_ids_.begin(), raw_ids_.end(), key) != raw_ids_.end()) {
      id = key;
    } else if ((key & 0x7FFFFFFFu) <= 0x7FF && std::find(raw_ids_.begin(), raw_ids_.end(), other) != raw_ids_.end()) {
      id = other;
    } else {
      return false;
    }
    return true;
  }

  // The message and signal a pending statement names.
  std::pair<MessageDef*, SignalDef*> target(const Pending& p, const char* statement) {
    std::uint32_t key = p.key;
    if (!known_message(key)) fail(p.line, std::string(statement) + " for unknown message id " + std::to_string(p.key & 0x7FFFFFFFu));
    for (MessageDef& m : dbc_.messages) {
      if (message_key(m) != key) continue;
      for (SignalDef& sd : m.signals)
        if (sd.name == p.signal) return {&m, &sd};
      fail(p.line, std::string(statement) + ": message '" + m.name + "' has no signal '" + p.signal + "'");
    }
    fail(p.line, std::string(statement) + " for unknown message id " + std::to_string(p.key & 0x7FFFFFFFu));
  }

  void resolve_signal_statements() {
    for (const Pending& p : valtype_) {
      SignalDef& sd = *target(p, "SIG_VALTYPE_").second;
      const unsigned want = p.type == SignalType::kFloat32 ? 32 : p.type == SignalType::kFloat64 ? 64 : sd.length;
      if (sd.length != want)
        fail(p.line, "signal '" + sd.name + "': " + std::to_string(sd.length) + " bits cannot hold a " +
                         (p.type == SignalType::kFloat32 ? "float (32 bits)" : "double (64 bits)"));
      sd.type = p.type;
    }
    for (const Pending& p : val_) target(p, "VAL_").second->values = p.values;
    for (const Pending& p : mulval_) (void)target(p, "SG_MUL_VAL_");  // refuses an unknown message or signal
    for (MessageDef& m : dbc_.messages) resolve_mux(m);
  }

  // Each multiplexed signal gets its switch: SG_MUL_VAL_'s, else the message's only multiplexor.
  void resolve_mux(MessageDef& m) {
    std::vector<std::size_t> muxers;
    for (std::size_t i = 0; i < m.signals.size(); ++i)
      if (m.signals[i].is_multiplexor) muxers.push_back(i);
    auto index_of = [&](const std::string& name) {
      for (std::size_t i = 0; i < m.signals.size(); ++i)
        if (m.signals[i].name == name) return i;
      return SignalDef::kNoSwitch;
    };
    for (const Pending& p : mulval_) {
      std::uint32_t key = p.key;
      if (!known_message(key) || key != message_key(m)) continue;
      SignalDef& sd = *target(p, "SG_MUL_VAL_").second;
      const std::size_t sw = index_of(p.switch_name);
      if (sw == SignalDef::kNoSwitch || !m.signals[sw].is_multiplexor)
        fail(p.line, "SG_MUL_VAL_: '" + p.switch_name + "' is no multiplexor (M) signal of message '" + m.name + "'");
      if (sd.mux_ranges.empty()) fail(p.line, "SG_MUL_VAL_: signal '" + sd.name + "' is not multiplexed (no mN)");
      if (sd.multiplexed()) fail(p.line, "SG_MUL_VAL_: signal '" + sd.name + "' given a multiplexor twice");
      sd.mux_switch = sw;
      sd.mux_ranges = p.ranges;
    }
    for (SignalDef& sd : m.signals) {
      if (sd.mux_ranges.empty() || sd.multiplexed()) continue;
      const auto self = static_cast<std::size_t>(&sd - m.signals.data());
      std::vector<std::size_t> others;
      for (std::size_t i : muxers)
        if (i != self) others.push_back(i);
      if (others.size() != 1)
        fail(sd.line, "signal '" + sd.name + "' is multiplexed (m" + std::to_string(sd.mux_ranges[0].lo) + ") but message '" +
                          m.name + "' has " + std::to_string(others.size()) + " other multiplexor signals" +
                          (others.size() > 1 ? " and no SG_MUL_VAL_ for it" : ""));
      sd.mux_switch = others[0];
    }
    // Extended multiplexing nests; a switch that depends on itself is never present.
    for (const SignalDef& sd : m.signals) {
      const SignalDef* cur = &sd;
      for (std::size_t depth = 0; cur->multiplexed(); ++depth) {
        if (depth > m.signals.size()) fail(sd.line, "signal '" + sd.name + "': its multiplexors form a cycle");
        cur = &m.signals[cur->mux_switch];
      }
    }
  }

  bool assigned(const std::string& name, std::uint32_t raw_id) const {
    for (const AttrAssign& a : assigns_)
      if (a.def->name == name && a.obj == ObjType::kMessage && a.raw_id == raw_id) return true;
    return false;
  }

  // The value of an attribute for one object: its BA_, else the BA_DEF_DEF_ default.
  const AttrValue* lookup(const std::string& name, ObjType obj, std::uint32_t raw_id) const {
    for (auto it = assigns_.rbegin(); it != assigns_.rend(); ++it)
      if (it->def->name == name && it->obj == obj && (obj != ObjType::kMessage || it->raw_id == raw_id)) return &it->value;
    for (const AttrDef& d : defs_)
      if (d.name == name && d.obj == obj && d.has_default) return &d.def;
    return nullptr;
  }

  void finish() {
    resolve_signal_statements();
    const std::unordered_set<std::string> nodes(dbc_.nodes.begin(), dbc_.nodes.end());
    auto known = [&](const std::string& n) { return n == kNoNode || nodes.count(n) != 0; };

    if (const AttrValue* v = lookup("Baudrate", ObjType::kNetwork, 0)) dbc_.bitrate = v->num;
    if (const AttrValue* v = lookup("BaudrateCANFD", ObjType::kNetwork, 0)) dbc_.data_bitrate = v->num;
    if (!(dbc_.bitrate > 0) || !(dbc_.data_bitrate > 0)) fail(0, "Baudrate and BaudrateCANFD must be positive");

    for (MessageDef& m : dbc_.messages) {
      const std::uint32_t raw_id = message_key(m);
      // Hand-edited files name nodes BU_ does not list (opendbc's "XXX"): kept, and listed, so
      // that the codec can refuse them in the frame map.
      auto note = [&](const std::string& n) {
        if (!known(n) && std::find(dbc_.undeclared_nodes.begin(), dbc_.undeclared_nodes.end(), n) == dbc_.undeclared_nodes.end())
          dbc_.undeclared_nodes.push_back(n);
      };
      note(m.sender);
      for (const SignalDef& s : m.signals)
        for (const std::string& r : s.receivers) note(r);

      if (const AttrValue* v = lookup("GenMsgCycleTime", ObjType::kMessage, raw_id)) {
        if (v->num < 0) fail(m.line, "message '" + m.name + "': negative GenMsgCycleTime");
        m.cycle_time_ms = v->num;
      }
      if (const AttrValue* v = lookup("GenMsgSendType", ObjType::kMessage, raw_id)) m.event = (v->str == "Event");
      if (const AttrValue* v = lookup("GenMsgDelayTime", ObjType::kMessage, raw_id)) {
        if (v->num < 0) fail(m.line, "message '" + m.name + "': negative GenMsgDelayTime");
        m.min_gap_ms = v->num;
      }
      bool brs = false;
      if (const AttrValue* v = lookup("CANFD_BRS", ObjType::kMessage, raw_id)) brs = (v->str == "1" || v->num != 0);
      // The id says standard or extended; a VFrameFormat only from the default (most files'
      // default is StandardCAN, extended messages or not) says only classic or FD.
      const bool assigned_format = assigned("VFrameFormat", raw_id);
      if (const AttrValue* v = lookup("VFrameFormat", ObjType::kMessage, raw_id)) {
        // Enum index: 0 StandardCAN, 1 ExtendedCAN, 14 StandardCAN_FD, 15 ExtendedCAN_FD. An INT or
        // FLOAT attribute may hold any number: -1 (not supported) for one that is no index.
        const bool index = v->num >= 0 && v->num <= 15 && v->num == std::floor(v->num);
        const int idx = index ? static_cast<int>(v->num) : -1;
        m.fd = (idx == 14 || idx == 15);
        const bool ext_format = (idx == 1 || idx == 15);
        if (assigned_format && (idx == 0 || idx == 1 || idx == 14 || idx == 15) && ext_format != m.extended)
          fail(m.line, "message '" + m.name + "': VFrameFormat " + v->str + " disagrees with its " +
                           (m.extended ? "extended" : "standard") + " id");
        if (!(idx == 0 || idx == 1 || idx == 14 || idx == 15))
          fail(m.line, "message '" + m.name + "': VFrameFormat " + std::to_string(idx) + " (" + v->str + ") not supported");
      }
      // Over 8 bytes a frame can only be FD: a file that does not say (opendbc's FD maps) is taken
      // so; one whose message says classic is refused below.
      if (!assigned_format && m.size > 8) m.fd = true;
      m.brs = m.fd && brs;  // BRS only exists on FD frames
      if (const AttrValue* v = lookup("E2E_DataID", ObjType::kMessage, raw_id)) {
        if (v->num < 0 || v->num > 65535) fail(m.line, "message '" + m.name + "': E2E_DataID not in 0..65535");
        m.e2e_data_id = static_cast<std::uint16_t>(v->num);
      }
      if (const AttrValue* v = lookup("E2E_Profile", ObjType::kMessage, raw_id)) {
        if (v->str == "P01" || v->str == "1") m.e2e_profile = 1;
        else if (v->str == "P05" || v->str == "5") m.e2e_profile = 5;
        else if (v->str == "None" || v->str == "0") m.e2e_profile = 0;
        else fail(m.line, "message '" + m.name + "': E2E_Profile " + v->str + " is not None, P01 or P05");
      }
      if (m.fd) {
        if (!valid_fd_length(m.size))
          fail(m.line, "message '" + m.name + "': size " + std::to_string(m.size) +
                           " is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
      } else if (m.size > 8) {
        fail(m.line, "message '" + m.name + "': size " + std::to_string(m.size) +
                         " exceeds 8 bytes on classic CAN (VFrameFormat is not CAN FD)");
      }
    }
  }

  std::string source_;
  std::vector<Token> toks_;
  std::size_t pos_ = 0;
  Dbc dbc_;
  std::vector<AttrDef> defs_;
  std::vector<AttrAssign> assigns_;
  std::vector<std::uint32_t> raw_ids_;  // ids of the BO_ seen so far (message_key)
  std::vector<Pending> val_, valtype_, mulval_;  // the statements above, in file order
};

}  // namespace

DbcError::DbcError(const std::string& source, std::size_t line, const std::string& message)
    : std::runtime_error(format_error(source, line, message)), source_(source), line_(line), message_(message) {}

const SignalDef* MessageDef::find(std::string_view signal_name) const {
  for (const SignalDef& s : signals)
    if (s.name == signal_name) return &s;
  return nullptr;
}

const MessageDef* Dbc::find(std::string_view name) const {
  for (const MessageDef& m : messages)
    if (m.name == name) return &m;
  return nullptr;
}

const MessageDef* Dbc::find_id(std::uint32_t id, bool extended) const {
  for (const MessageDef& m : messages)
    if (m.id == id && m.extended == extended) return &m;
  return nullptr;
}

Dbc parse_dbc(std::string_view text, const std::string& source_name) { return Parser(text, source_name).run(); }

Dbc load_dbc(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DbcError(path, 0, std::string("cannot read the DBC file (") + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw DbcError(path, 0, "error reading the DBC file");
  return parse_dbc(ss.str(), path);
}

}  // namespace exc::protocol
