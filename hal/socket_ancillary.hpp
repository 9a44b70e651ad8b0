#pragma once
// The ancillary data both socket back-ends ask the kernel for: the receive timestamp
// (SO_TIMESTAMPNS) and the socket's cumulative drop count (SO_RXQ_OVFL).
#include <sys/socket.h>
#include <time.h>

#include <cstdint>
#include <cstring>

namespace exc::hal {

struct ReceiveAncillary {
  std::int64_t timestamp_ns = 0;   // CLOCK_REALTIME, 0 if the kernel gave none
  std::uint32_t new_drops = 0;     // frames/datagrams the socket dropped since the previous read
};

// kernel_drops holds the last cumulative (32-bit, wrapping) count and is advanced.
inline ReceiveAncillary read_ancillary(msghdr& msg, std::uint32_t& kernel_drops) noexcept {
  ReceiveAncillary a;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      a.timestamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t total = 0;
      std::memcpy(&total, CMSG_DATA(c), sizeof total);
      a.new_drops = static_cast<std::uint32_t>(total - kernel_drops);
      kernel_drops = total;
    }
  }
  return a;
}

}  // namespace exc::hal
