#include "hal/udp_bus_port.hpp"

#include "hal/socket_ancillary.hpp"

#include <arpa/inet.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "hal/error_frames.hpp"
#include "hal/rt_clock.hpp"
#include "hal/wait_fd.hpp"

namespace exc::hal {
namespace {

// Large receive buffers ask for privilege beyond rmem_max; as root take it, else what is allowed.
void set_buffer(int fd, int force_opt, int opt, int bytes) noexcept {
  if (::setsockopt(fd, SOL_SOCKET, force_opt, &bytes, sizeof bytes) == 0) return;
  ::setsockopt(fd, SOL_SOCKET, opt, &bytes, sizeof bytes);
}

}  // namespace

UdpBusPort::UdpBusPort(const std::string& hub_host, std::uint16_t hub_port, const PortOptions& options,
                       std::uint16_t local_port, std::size_t ring_capacity)
    : name_("udp:" + hub_host + ":" + std::to_string(hub_port)),
      node_name_(options.node_name),
      fd_frames_(options.fd),
      error_frames_(options.error_frames),
      filter_(options.rx_ids),
      ring_(ring_capacity),
      rx_(std::make_unique<std::uint8_t[]>(cannelloni::kMaxDatagramSize)) {
  const std::string who = node_name_.empty() ? name_ : name_ + " (" + node_name_ + ")";
  const auto fail = [&](const std::string& what, int e) {
    const std::string text = who + ": " + what + " (" + std::strerror(e) + ")";
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    return BusError(text);
  };
  sockaddr_in hub{};
  hub.sin_family = AF_INET;
  hub.sin_port = htons(hub_port);
  if (::inet_pton(AF_INET, hub_host.c_str(), &hub.sin_addr) != 1) {
    throw BusError(who + ": '" + hub_host + "' is not an IPv4 address");
  }
  if (hub_port == 0) throw BusError(who + ": hub port 0");

  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw fail("cannot open a UDP socket", errno);
  set_buffer(fd_, SO_RCVBUFFORCE, SO_RCVBUF,
             options.receive_buffer_bytes > 0 ? options.receive_buffer_bytes : kReceiveBufferBytes);
  const int on = 1;
  // qemu-user (the ECU build's tests) emulates neither option (ENOPROTOOPT). Without
  // SO_RXQ_OVFL the hub's sequence gaps alone count the loss; without SO_TIMESTAMPNS a frame is
  // stamped when it is read.
  if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0 && errno != ENOPROTOOPT)
    throw fail("SO_RXQ_OVFL", errno);
  if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) {
    if (errno != ENOPROTOOPT) throw fail("SO_TIMESTAMPNS", errno);
    kernel_stamps_ = false;
  }

  // A hub on loopback: stay on loopback, nothing reachable from outside.
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(local_port);
  const bool loopback = (ntohl(hub.sin_addr.s_addr) >> 24) == 127;
  local.sin_addr.s_addr = loopback ? htonl(INADDR_LOOPBACK) : htonl(INADDR_ANY);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) < 0) {
    throw fail("cannot bind local UDP port " + std::to_string(local_port), errno);
  }
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&hub), sizeof hub) < 0) {
    throw fail("cannot connect to the hub", errno);
  }
  socklen_t len = sizeof local;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &len) < 0) throw fail("getsockname", errno);
  local_port_ = ntohs(local.sin_port);
  send_join();
}

UdpBusPort::~UdpBusPort() {
  if (fd_ >= 0) ::close(fd_);
}

ssize_t UdpBusPort::send_datagram(std::size_t size) noexcept {
  // A connected UDP socket reports an ICMP "port unreachable" for an EARLIER datagram (no hub
  // yet) as ECONNREFUSED on the next send, and drops that one: try once more.
  bool retried = false;
  for (;;) {
    const ssize_t w = ::send(fd_, tx_.data(), size, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (w < 0 && (errno == EINTR || (errno == ECONNREFUSED && !retried))) {
      retried = retried || errno == ECONNREFUSED;
      continue;
    }
    return w;
  }
}

void UdpBusPort::send_join() noexcept {
  cannelloni::encode_header(tx_, tx_seq_, 0);
  if (send_datagram(cannelloni::kHeaderSize) == static_cast<ssize_t>(cannelloni::kHeaderSize)) ++tx_seq_;
  last_tx_ns_ = monotonic_ns();
}

void UdpBusPort::keep_alive() noexcept {
  if (monotonic_ns() - last_tx_ns_ >= kKeepAliveIntervalNs) send_join();
}

std::size_t UdpBusPort::encode_into_tx(const protocol::Frame& f, std::size_t offset) noexcept {
  if (f.fd() && !fd_frames_) return 0;
  return cannelloni::encode_frame(f, std::span(tx_).subspan(offset));
}

SendResult UdpBusPort::transmit(std::size_t size, std::size_t count) noexcept {
  cannelloni::encode_header(tx_, tx_seq_, static_cast<std::uint16_t>(count));
  const ssize_t w = send_datagram(size);
  if (w == static_cast<ssize_t>(size)) {
    ++tx_seq_;
    stats_.tx_frames += count;
    last_tx_ns_ = monotonic_ns();  // a node that sends needs no keep-alive
    return SendResult::kOk;
  }
  if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    stats_.tx_overruns += count;
    return SendResult::kTxOverrun;
  }
  // ECONNREFUSED twice: the hub is not there.
  stats_.tx_errors += count;
  return SendResult::kError;
}

SendResult UdpBusPort::send(const protocol::Frame& frame) noexcept {
  const std::size_t n = encode_into_tx(frame, cannelloni::kHeaderSize);
  if (n == 0) {
    ++stats_.tx_errors;
    return SendResult::kError;
  }
  return transmit(cannelloni::kHeaderSize + n, 1);
}

std::size_t UdpBusPort::send_batch(std::span<const protocol::Frame> frames) noexcept {
  std::size_t refused = 0;
  while (!frames.empty()) {
    std::size_t size = cannelloni::kHeaderSize, count = 0, taken = 0;
    for (; taken < frames.size() && count < kMaxBatchFrames; ++taken) {
      const std::size_t n = encode_into_tx(frames[taken], size);  // tx_ holds kMaxBatchFrames of any size
      if (n == 0) {
        ++stats_.tx_errors;
        ++refused;
        continue;
      }
      size += n;
      ++count;
    }
    frames = frames.subspan(taken);
    if (count > 0 && transmit(size, count) != SendResult::kOk) refused += count;
  }
  return refused;
}

bool UdpBusPort::read_datagram() noexcept {
  iovec iov{rx_.get(), cannelloni::kMaxDatagramSize};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control_;
  msg.msg_controllen = sizeof control_;
  ssize_t n = -1;
  do {
    n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return false;  // EAGAIN, or ECONNREFUSED (no hub yet): nothing to read

  const ReceiveAncillary anc = read_ancillary(msg, kernel_drops_);
  const std::int64_t stamp = kernel_stamps_ ? anc.timestamp_ns : realtime_ns();
  const std::uint32_t socket_drops = anc.new_drops;  // datagrams our own socket dropped since the last one we read

  const std::span<const std::uint8_t> datagram(rx_.get(), static_cast<std::size_t>(n));
  cannelloni::Header h;
  if (cannelloni::validate_datagram(datagram, h) != cannelloni::ParseError::kNone ||
      (msg.msg_flags & MSG_TRUNC)) {
    ++stats_.rx_malformed;
    return true;
  }
  // The seq gap counts everything lost after the hub numbered it (its own random drops, a full
  // send buffer, our socket overflowing), modulo 256; our socket's drop count says how many
  // whole wraps a long overflow hid.
  std::uint64_t missing = static_cast<std::uint8_t>(h.seq_no - rx_expected_seq_);
  if (socket_drops > missing) missing += (socket_drops - missing + 255) / 256 * 256;
  stats_.rx_drops += missing;
  rx_expected_seq_ = static_cast<std::uint8_t>(h.seq_no + 1);

  cannelloni::FrameReader reader(datagram);
  protocol::Frame f;
  while (reader.next(f)) {
    if (f.error() ? !error_frames_ : (!filter_.accepts(f) || (f.fd() && !fd_frames_))) continue;
    f.timestamp_ns = stamp;
    if (!ring_.push(f)) ++stats_.rx_drops;
  }
  return true;
}

bool UdpBusPort::receive(protocol::Frame& out) noexcept {
  keep_alive();
  // Bounded: a stream of malformed or filtered datagrams must not keep the caller here.
  for (int i = 0; i < 64; ++i) {
    if (ring_.pop(out)) {
      count_delivered(out, stats_);
      return true;
    }
    if (!read_datagram()) return false;
  }
  if (!ring_.pop(out)) return false;
  count_delivered(out, stats_);
  return true;
}

bool UdpBusPort::wait_readable(std::chrono::nanoseconds timeout) noexcept {
  if (!ring_.empty()) return true;
  keep_alive();
  return wait_fd_readable(fd_, timeout);
}

}  // namespace exc::hal
