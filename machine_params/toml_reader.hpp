#pragma once
// A validating reader over a toml++ table: every key is checked for presence, type and range,
// and keys nobody asked for are reported as unknown. Problems are collected, not thrown, so that
// one run names every bad key. Used for the machine file and the scenario files.
#include <array>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace exc {

class TomlReader {
 public:
  TomlReader(const toml::table* table, std::string path, std::vector<std::string>* problems);

  bool has(std::string_view key) const;
  // Reads a number in [min, max] (in the file's unit) and returns it times `to_si`.
  double number(std::string_view key, double min, double max, double to_si = 1.0);
  double number_or(std::string_view key, double fallback, double min, double max, double to_si = 1.0);
  long long integer(std::string_view key, long long min, long long max);
  std::string string(std::string_view key, const std::vector<std::string>& allowed);
  std::string string_or(std::string_view key, const std::string& fallback, const std::vector<std::string>& allowed);
  template <std::size_t N>
  std::array<double, N> numbers(std::string_view key, double min, double max, double to_si = 1.0) {
    std::array<double, N> out{};
    std::vector<double> v = numbers_dynamic(key, N, min, max, to_si);
    for (std::size_t i = 0; i < N && i < v.size(); ++i) out[i] = v[i];
    return out;
  }
  // An array of [x, y] pairs, between min_count and max_count of them, each coordinate in [min, max].
  std::vector<std::array<double, 2>> points2(std::string_view key, std::size_t min_count, std::size_t max_count,
                                             double min, double max);
  // A required sub-table; a reader over nothing when absent (the absence is reported).
  TomlReader table(std::string_view key);
  // An optional array of tables, e.g. [[disturbance]].
  std::vector<TomlReader> array_of_tables(std::string_view key);
  // Reports every key of this table that no call above asked for.
  void finish();

  const std::string& path() const { return path_; }
  void problem(const std::string& message) { problems_->push_back(message); }

 private:
  std::string full(std::string_view key) const;
  const toml::node* get(std::string_view key);
  std::vector<double> numbers_dynamic(std::string_view key, std::size_t n, double min, double max, double to_si);

  const toml::table* table_;
  std::string path_;
  std::vector<std::string>* problems_;
  std::set<std::string, std::less<>> seen_;
};

// Text the TOML parser must not be given: toml++ 3.3.0 (Debian 12) reaches
// __builtin_unreachable, undefined behaviour, when it asks whether certain non-ASCII characters
// are whitespace (is_non_ascii_horizontal_whitespace; marzer/tomlplusplus#190, #295), which it
// may do anywhere but in a comment. Returns the first such character outside a comment (the guard
// follows TOML's strings to know where comments are) as a problem naming its line, or "" (call
// before toml::parse). Cost: one pass over the text, no allocation unless it finds one.
std::string toml_unsafe_text(std::string_view text);

}  // namespace exc
