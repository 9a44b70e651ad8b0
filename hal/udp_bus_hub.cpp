#include "hal/udp_bus_hub.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "hal/cannelloni_format.hpp"
#include "hal/rt_clock.hpp"
#include "hal/wait_fd.hpp"

namespace exc::hal {
namespace {

std::string to_text(const sockaddr_in& a) {
  char host[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &a.sin_addr, host, sizeof host);
  return std::string(host) + ":" + std::to_string(ntohs(a.sin_port));
}

sockaddr_in to_sockaddr(const HostPort& hp) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(hp.port);
  if (::inet_pton(AF_INET, hp.host.c_str(), &a.sin_addr) != 1) {
    throw BusError("UDP bus hub peer '" + hp.host + "' is not an IPv4 address");
  }
  return a;
}

bool same(const sockaddr_in& a, const sockaddr_in& b) noexcept {
  return a.sin_port == b.sin_port && a.sin_addr.s_addr == b.sin_addr.s_addr;
}

void check_probability(double p) {
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::invalid_argument("drop probability " + std::to_string(p) + " not in 0..1");
  }
}

void set_buffer(int fd, int force_opt, int opt, int bytes) noexcept {
  if (::setsockopt(fd, SOL_SOCKET, force_opt, &bytes, sizeof bytes) == 0) return;
  ::setsockopt(fd, SOL_SOCKET, opt, &bytes, sizeof bytes);
}

HubOptions options_for(std::string_view listen) {
  HubOptions o;
  o.listen = parse_host_port(listen, "UDP bus hub: listen address '" + std::string(listen) + "'", true);
  return o;
}

}  // namespace

UdpBusHub::UdpBusHub(std::string_view listen) : UdpBusHub(options_for(listen)) {}

UdpBusHub::UdpBusHub(const HubOptions& options)
    : max_peers_(options.max_peers),
      drop_probability_(options.drop_probability),
      rng_(options.seed),
      buffer_(std::make_unique<std::uint8_t[]>(cannelloni::kMaxDatagramSize)) {
  check_probability(options.drop_probability);
  const sockaddr_in listen = to_sockaddr(options.listen);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw BusError(std::string("UDP bus hub: cannot open a UDP socket (") + std::strerror(errno) + ")");
  // Room for bursts from every node while the loop is descheduled; a drop here shows as a gap.
  set_buffer(fd_, SO_RCVBUFFORCE, SO_RCVBUF, kSocketBufferBytes);
  set_buffer(fd_, SO_SNDBUFFORCE, SO_SNDBUF, kSocketBufferBytes);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&listen), sizeof listen) < 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw BusError("cannot listen on " + options.listen.text() + " (" + std::strerror(e) + ")");
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  self_ = bound;
  port_ = ntohs(bound.sin_port);
  address_ = to_text(bound);
  peers_.reserve(max_peers_);
  for (const HostPort& p : options.static_peers) add_static_peer(p);
}

UdpBusHub::~UdpBusHub() {
  if (fd_ >= 0) ::close(fd_);
}

void UdpBusHub::add_static_peer(const HostPort& peer) {
  const sockaddr_in a = to_sockaddr(peer);
  if (same(a, self_)) throw BusError("UDP bus hub: static peer " + peer.text() + " is the hub itself");
  for (Peer& p : peers_) {
    if (same(p.addr, a)) {
      p.stats.is_static = true;
      return;
    }
  }
  Peer p;
  p.addr = a;
  p.stats.address = to_text(a);
  p.stats.is_static = true;
  peers_.push_back(p);
}

void UdpBusHub::set_drop_probability(double p) {
  check_probability(p);
  drop_probability_ = p;
}

UdpBusHub::Peer* UdpBusHub::find_or_add(const sockaddr_in& from) {
  for (Peer& p : peers_) {
    if (same(p.addr, from)) return &p;
  }
  if (peers_.size() >= max_peers_) {
    // Full: forget the dynamic peer heard from longest ago (a node that restarted elsewhere).
    auto stalest = peers_.end();
    for (auto it = peers_.begin(); it != peers_.end(); ++it) {
      if (!it->stats.is_static && (stalest == peers_.end() || it->last_heard_ns < stalest->last_heard_ns)) stalest = it;
    }
    if (stalest == peers_.end()) return nullptr;
    peers_.erase(stalest);
    ++totals_.evicted_peers;
  }
  Peer p;
  p.addr = from;
  p.stats.address = to_text(from);
  peers_.push_back(p);
  return &peers_.back();
}

void UdpBusHub::handle(std::size_t size, const sockaddr_in& from) {
  ++totals_.rx_datagrams;
  if (same(from, self_)) {
    ++totals_.from_self;
    return;
  }
  Peer* src = find_or_add(from);
  if (src == nullptr) {
    ++totals_.rejected_peers;
    return;
  }
  src->last_heard_ns = monotonic_ns();
  const std::size_t src_index = static_cast<std::size_t>(src - peers_.data());
  ++src->stats.rx_datagrams;
  const std::span<std::uint8_t> datagram(buffer_.get(), size);
  cannelloni::Header h;
  if (cannelloni::validate_datagram(datagram, h) != cannelloni::ParseError::kNone) {
    ++src->stats.rx_malformed;
    ++totals_.rx_malformed;
    return;
  }
  if (src->has_rx_seq) {
    const std::uint8_t gap = static_cast<std::uint8_t>(h.seq_no - src->rx_expected_seq);
    src->stats.rx_gaps += gap;
    totals_.rx_gaps += gap;
  }
  src->has_rx_seq = true;
  src->rx_expected_seq = static_cast<std::uint8_t>(h.seq_no + 1);
  src->stats.rx_frames += h.count;
  if (h.count == 0) return;  // a join (or keep-alive): nothing to carry

  for (std::size_t i = 0; i < peers_.size(); ++i) {
    if (i == src_index) continue;
    Peer& dst = peers_[i];
    datagram[2] = dst.tx_seq++;  // the destination's own numbering: it detects loss on its link
    if (drop_probability_ > 0.0 && uniform_(rng_) < drop_probability_) {
      ++dst.stats.tx_dropped;
      ++totals_.dropped;
      continue;
    }
    ssize_t w = -1;
    do {
      w = ::sendto(fd_, datagram.data(), size, MSG_DONTWAIT | MSG_NOSIGNAL,
                   reinterpret_cast<const sockaddr*>(&dst.addr), sizeof dst.addr);
    } while (w < 0 && errno == EINTR);
    if (w == static_cast<ssize_t>(size)) {
      ++dst.stats.tx_datagrams;
      dst.stats.tx_frames += h.count;
      ++totals_.forwarded;
    } else {
      ++dst.stats.tx_errors;
      ++totals_.tx_errors;
    }
  }
}

std::size_t UdpBusHub::poll_once(std::chrono::nanoseconds timeout) {
  if (!wait_fd_readable(fd_, timeout)) return 0;
  std::size_t handled = 0;
  while (handled < 512) {
    sockaddr_in from{};
    socklen_t from_len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buffer_.get(), cannelloni::kMaxDatagramSize, MSG_DONTWAIT,
                                 reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;  // EAGAIN: drained
    }
    if (from.sin_family != AF_INET) continue;
    handle(static_cast<std::size_t>(n), from);
    ++handled;
  }
  return handled;
}

std::vector<HubPeerStats> UdpBusHub::peer_stats() const {
  std::vector<HubPeerStats> out;
  out.reserve(peers_.size());
  for (const Peer& p : peers_) out.push_back(p.stats);
  return out;
}

const HubPeerStats* UdpBusHub::find_peer(std::string_view address) const noexcept {
  for (const Peer& p : peers_) {
    if (p.stats.address == address) return &p.stats;
  }
  return nullptr;
}

std::string UdpBusHub::stats_report() const {
  std::ostringstream s;
  for (const Peer& p : peers_) {
    const HubPeerStats& st = p.stats;
    s << "peer " << st.address << (st.is_static ? " (static)" : "") << ": rx_datagrams " << st.rx_datagrams
      << " rx_frames " << st.rx_frames << " rx_malformed " << st.rx_malformed << " rx_gaps " << st.rx_gaps
      << " tx_datagrams " << st.tx_datagrams << " tx_frames " << st.tx_frames << " tx_dropped " << st.tx_dropped << " tx_errors " << st.tx_errors
      << "\n";
  }
  s << "total: peers " << peers_.size() << " rx_datagrams " << totals_.rx_datagrams << " rx_malformed "
    << totals_.rx_malformed << " rx_gaps " << totals_.rx_gaps << " forwarded " << totals_.forwarded << " dropped "
    << totals_.dropped << " tx_errors " << totals_.tx_errors << " rejected_peers " << totals_.rejected_peers
    << " evicted_peers " << totals_.evicted_peers << "\n";
  return s.str();
}

}  // namespace exc::hal
