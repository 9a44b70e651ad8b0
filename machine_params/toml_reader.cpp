#include "machine_params/toml_reader.hpp"

#include <cmath>
#include <sstream>

namespace exc {

namespace {
std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}
std::optional<double> as_number(const toml::node& n) {
  if (auto d = n.as_floating_point()) return d->get();
  if (auto i = n.as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}
}  // namespace

TomlReader::TomlReader(const toml::table* table, std::string path, std::vector<std::string>* problems)
    : table_(table), path_(std::move(path)), problems_(problems) {}

std::string TomlReader::full(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool TomlReader::has(std::string_view key) const { return table_ && table_->contains(key); }

const toml::node* TomlReader::get(std::string_view key) {
  seen_.emplace(key);
  if (!table_) return nullptr;  // the parent's absence was already reported
  const toml::node* n = table_->get(key);
  if (!n) problems_->push_back(full(key) + ": missing");
  return n;
}

double TomlReader::number(std::string_view key, double min, double max, double to_si) {
  const toml::node* n = get(key);
  if (!n) return 0.0;
  auto v = as_number(*n);
  if (!v) {
    problems_->push_back(full(key) + ": expected a number, got " + type_name(*n));
    return 0.0;
  }
  if (!std::isfinite(*v) || *v < min || *v > max) {
    problems_->push_back(full(key) + " = " + fmt(*v) + " is out of range [" + fmt(min) + ", " + fmt(max) + "]");
    return 0.0;
  }
  return *v * to_si;
}

double TomlReader::number_or(std::string_view key, double fallback, double min, double max, double to_si) {
  if (!has(key)) {
    seen_.emplace(key);
    return fallback * to_si;
  }
  return number(key, min, max, to_si);
}

long long TomlReader::integer(std::string_view key, long long min, long long max) {
  const toml::node* n = get(key);
  if (!n) return 0;
  auto i = n->as_integer();
  if (!i) {
    problems_->push_back(full(key) + ": expected an integer, got " + type_name(*n));
    return 0;
  }
  if (i->get() < min || i->get() > max) {
    problems_->push_back(full(key) + " = " + std::to_string(i->get()) + " is out of range [" + std::to_string(min) +
                         ", " + std::to_string(max) + "]");
    return 0;
  }
  return i->get();
}

std::string TomlReader::string(std::string_view key, const std::vector<std::string>& allowed) {
  const toml::node* n = get(key);
  if (!n) return {};
  auto s = n->as_string();
  if (!s) {
    problems_->push_back(full(key) + ": expected a string, got " + type_name(*n));
    return {};
  }
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& a : allowed) {
      ok = ok || a == s->get();
      list += (list.empty() ? "" : ", ") + a;
    }
    if (!ok) {
      problems_->push_back(full(key) + " = \"" + s->get() + "\" is not one of: " + list);
      return {};
    }
  }
  return s->get();
}

std::string TomlReader::string_or(std::string_view key, const std::string& fallback,
                                  const std::vector<std::string>& allowed) {
  if (!has(key)) {
    seen_.emplace(key);
    return fallback;
  }
  return string(key, allowed);
}

std::vector<double> TomlReader::numbers_dynamic(std::string_view key, std::size_t n, double min, double max,
                                                double to_si) {
  std::vector<double> out(n, 0.0);
  const toml::node* node = get(key);
  if (!node) return out;
  auto arr = node->as_array();
  if (!arr || arr->size() != n) {
    problems_->push_back(full(key) + ": expected an array of " + std::to_string(n) + " numbers");
    return out;
  }
  for (std::size_t i = 0; i < n; ++i) {
    auto v = as_number(*arr->get(i));
    std::string name = full(key) + "[" + std::to_string(i) + "]";
    if (!v) {
      problems_->push_back(name + ": expected a number, got " + type_name(*arr->get(i)));
    } else if (!std::isfinite(*v) || *v < min || *v > max) {
      problems_->push_back(name + " = " + fmt(*v) + " is out of range [" + fmt(min) + ", " + fmt(max) + "]");
    } else {
      out[i] = *v * to_si;
    }
  }
  return out;
}

std::vector<std::array<double, 2>> TomlReader::points2(std::string_view key, std::size_t min_count,
                                                     std::size_t max_count, double min, double max) {
  std::vector<std::array<double, 2>> out;
  const toml::node* node = get(key);
  if (!node) return out;
  auto arr = node->as_array();
  if (!arr || arr->size() < min_count || arr->size() > max_count) {
    problems_->push_back(full(key) + ": expected an array of " + std::to_string(min_count) + " to " +
                         std::to_string(max_count) + " [x, y] pairs");
    return out;
  }
  bool ok = true;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string name = full(key) + "[" + std::to_string(i) + "]";
    auto pair = arr->get(i)->as_array();
    if (!pair || pair->size() != 2) {
      problems_->push_back(name + ": expected an [x, y] pair, got " + type_name(*arr->get(i)));
      ok = false;
      continue;
    }
    std::array<double, 2> p{};
    for (std::size_t k = 0; k < 2; ++k) {
      auto v = as_number(*pair->get(k));
      const std::string cname = name + "[" + std::to_string(k) + "]";
      if (!v) {
        problems_->push_back(cname + ": expected a number, got " + type_name(*pair->get(k)));
        ok = false;
      } else if (!std::isfinite(*v) || *v < min || *v > max) {
        problems_->push_back(cname + " = " + fmt(*v) + " is out of range [" + fmt(min) + ", " + fmt(max) + "]");
        ok = false;
      } else {
        p[k] = *v;
      }
    }
    out.push_back(p);
  }
  if (!ok) out.clear();
  return out;
}

TomlReader TomlReader::table(std::string_view key) {
  const toml::node* n = get(key);
  const toml::table* t = n ? n->as_table() : nullptr;
  if (n && !t) problems_->push_back(full(key) + ": expected a table, got " + type_name(*n));
  return TomlReader(t, full(key), problems_);
}

std::vector<TomlReader> TomlReader::array_of_tables(std::string_view key) {
  std::vector<TomlReader> out;
  seen_.emplace(key);
  if (!table_ || !table_->contains(key)) return out;
  auto arr = table_->get(key)->as_array();
  if (!arr) {
    problems_->push_back(full(key) + ": expected an array of tables");
    return out;
  }
  for (std::size_t i = 0; i < arr->size(); ++i) {
    auto t = arr->get(i)->as_table();
    std::string name = full(key) + "[" + std::to_string(i) + "]";
    if (!t) {
      problems_->push_back(name + ": expected a table");
      continue;
    }
    out.emplace_back(t, name, problems_);
  }
  return out;
}

void TomlReader::finish() {
  if (!table_) return;
  for (const auto& [k, v] : *table_) {
    if (!seen_.contains(k.str())) problems_->push_back(full(k.str()) + ": unknown key");
  }
}

namespace {
// The code points for which toml++ 3.3.0's is_non_ascii_horizontal_whitespace (impl/
// unicode_autogenerated.h) reaches TOML_UNREACHABLE: its table's blocks 0, 11 and 63 that the
// switch has no case for, i.e. U+00A1..U+0499, U+2C5E..U+3057 but U+3000, U+FB26..U+FEFE.
bool toml_unreachable_code_point(unsigned long c) {
  if (c < 0xA0 || c > 0xFEFF || c == 0xA0 || c == 0x3000 || c == 0xFEFF) return false;
  const unsigned long block = (c - 0xA0) / 0x3FA;
  return ((1ull << block) & 0x7FFFFFFFFFFFF75Eull) == 0 && block != 5 && block != 7;
}

// Where a byte of a TOML document is, as far as the guard below needs to know: a '#' starts a
// comment only outside strings, and a multi-line string may end on a line that starts with '#'.
enum class TomlSpan { kOutside, kComment, kBasic, kLiteral, kMultiBasic, kMultiLiteral };

// The number of consecutive `q` at s[i].
std::size_t run_of(std::string_view s, std::size_t i, char q) {
  std::size_t n = 0;
  while (i + n < s.size() && s[i + n] == q) ++n;
  return n;
}

// The span after the ASCII byte s[i], which was in `span`; advances i over a delimiter's other
// quotes and over an escaped quote or backslash.
TomlSpan next_span(std::string_view s, std::size_t& i, TomlSpan span) {
  const char b = s[i];
  if (b == '\n') return span == TomlSpan::kMultiBasic || span == TomlSpan::kMultiLiteral ? span : TomlSpan::kOutside;
  const bool escapes = span == TomlSpan::kBasic || span == TomlSpan::kMultiBasic;
  if (escapes && b == '\\' && i + 1 < s.size() && (s[i + 1] == '"' || s[i + 1] == '\\')) {
    ++i;
    return span;
  }
  switch (span) {
    case TomlSpan::kOutside:
      if (b == '#') return TomlSpan::kComment;
      if (b != '"' && b != '\'') return span;
      if (run_of(s, i, b) >= 3) {
        i += 2;
        return b == '"' ? TomlSpan::kMultiBasic : TomlSpan::kMultiLiteral;
      }
      return b == '"' ? TomlSpan::kBasic : TomlSpan::kLiteral;
    case TomlSpan::kBasic: return b == '"' ? TomlSpan::kOutside : span;
    case TomlSpan::kLiteral: return b == '\'' ? TomlSpan::kOutside : span;
    case TomlSpan::kMultiBasic:
    case TomlSpan::kMultiLiteral: {
      const char quote = span == TomlSpan::kMultiBasic ? '"' : '\'';
      const std::size_t n = b == quote ? run_of(s, i, quote) : 0;
      if (n < 3) return span;
      i += n - 1;  // the delimiter and up to two quotes of the string before it (more is toml++'s error)
      return TomlSpan::kOutside;
    }
    case TomlSpan::kComment: return span;
  }
  return span;
}

std::string unsafe_character_problem(std::size_t line, unsigned long c) {
  std::string hex;
  for (int shift = 12; shift >= 0; shift -= 4) hex += "0123456789ABCDEF"[(c >> shift) & 0xF];
  return "TOML syntax error at line " + std::to_string(line) + ": character U+" + hex +
         " (the TOML reader, toml++ 3.3.0, has undefined behaviour on U+00A1..U+0499, U+2C5E..U+3057 and "
         "U+FB26..U+FEFE outside comments: marzer/tomlplusplus#190; leave it out or write a string's as \\u" +
         hex + ")";
}
}  // namespace

std::string toml_unsafe_text(std::string_view s) {
  std::size_t line = 1;
  TomlSpan span = TomlSpan::kOutside;
  std::size_t i = s.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;  // a byte order mark, which toml++ skips
  for (; i < s.size(); ++i) {
    const auto b = static_cast<unsigned char>(s[i]);
    if (b < 0x80) {
      if (b == '\n') ++line;
      span = next_span(s, i, span);
      continue;
    }
    // In a comment toml++ only checks for control characters. Anywhere else it may ask whether a
    // character is whitespace (outside strings, after a line-ending backslash), so all is refused.
    if (span == TomlSpan::kComment || b < 0xC0 || b > 0xF7) continue;  // not a UTF-8 lead byte: toml++ refuses those
    // Decoded leniently: toml++ throws on a malformed sequence before it classifies anything.
    const std::size_t len = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : 2;
    unsigned long c = b & (0x7Fu >> len);
    for (std::size_t k = 1; k < len && i + k < s.size(); ++k) c = (c << 6) | (static_cast<unsigned char>(s[i + k]) & 0x3Fu);
    if (toml_unreachable_code_point(c)) return unsafe_character_problem(line, c);
  }
  return {};
}

}  // namespace exc
