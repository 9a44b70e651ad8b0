#pragma once
// printf-formatted text appended to a caller's fixed buffer, cut at its end, always terminated:
// what the device masters' describe() write. No allocation; for start-up and fault reports, not
// the period.
#include <cstdarg>
#include <cstddef>
#include <cstdio>
#include <span>

namespace exc::devices {

class TextOut {
 public:
  explicit TextOut(std::span<char> out) noexcept : out_(out) {
    if (!out_.empty()) out_[0] = '\0';
  }
  [[gnu::format(printf, 2, 3)]] void add(const char* fmt, ...) noexcept {
    if (used_ >= out_.size()) return;
    std::va_list args;
    va_start(args, fmt);
    const int n = std::vsnprintf(out_.data() + used_, out_.size() - used_, fmt, args);
    va_end(args);
    if (n > 0) used_ += static_cast<std::size_t>(n);
  }

 private:
  std::span<char> out_;
  std::size_t used_ = 0;
};

}  // namespace exc::devices
