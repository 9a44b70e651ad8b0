#pragma once
// The hub of the userspace UDP bus (udp_bus_port.hpp): a CAN bus made of UDP datagrams in
// cannelloni's format on 127.0.0.1.
//
// Bus semantics: every node receives every frame any other node sends (not its own), in the
// order the hub received them. How:
// - every datagram from a source address registers that address as a peer (nodes join with an
//   empty DATA datagram); static peers (--peer) are known from the start, so a real cannelloni
//   instance (sends to one remote, listens on its own port) joins: `cannelloni -I vcan0
//   -R 127.0.0.1 -r 29536 -l <its port>` with the hub given `--peer 127.0.0.1:<its port>`;
// - a valid DATA datagram with frames is forwarded unchanged, except its seq_no, to every OTHER
//   peer; the hub numbers each destination's datagrams itself (from 0 when it first learns the
//   peer), so every receiver can detect loss on its own link; empty datagrams are not forwarded;
// - the hub checks each source's seq_no and counts the gaps (datagrams lost on the way in);
// - malformed datagrams are counted and dropped;
// - the peer table is fixed (max_peers): when a new source finds it full, the dynamic peer heard
//   from longest ago makes room (nodes restart on new ephemeral ports; live nodes send a
//   keep-alive every second, so only dead ones are that stale); static peers stay;
// - with a drop probability it drops forwarded datagrams at random (after numbering them), for
//   tests of loss detection; the seed makes that repeatable.
// Single-threaded: the embedding code calls poll_once in its own loop (tests, the bench), or
// tools/bus/udp_bus_hub_main.cpp does.
#include <netinet/in.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "hal/bus_spec.hpp"

namespace exc::hal {

struct HubOptions {
  HostPort listen{kDefaultUdpHost, kDefaultUdpPort};  // port 0: any free port (tests)
  std::vector<HostPort> static_peers;
  double drop_probability = 0.0;  // 0..1, per forwarded datagram and destination
  std::uint64_t seed = 1;
  std::size_t max_peers = 64;     // table size; when full, the stalest dynamic peer is evicted
};

struct HubPeerStats {
  std::string address;  // "127.0.0.1:40001"
  bool is_static = false;
  std::uint64_t rx_datagrams = 0;  // datagrams from this peer, all of them
  std::uint64_t rx_frames = 0;     // frames in its valid datagrams
  std::uint64_t rx_malformed = 0;  // its datagrams we could not parse
  std::uint64_t rx_gaps = 0;       // datagrams missing in its sequence (lost before the hub)
  std::uint64_t tx_datagrams = 0;  // datagrams forwarded to it
  std::uint64_t tx_frames = 0;     // the frames in them
  std::uint64_t tx_dropped = 0;    // datagrams to it dropped on purpose (drop probability)
  std::uint64_t tx_errors = 0;     // datagrams to it the socket refused (full buffer, ...)
};

struct HubTotals {
  std::uint64_t rx_datagrams = 0;
  std::uint64_t rx_malformed = 0;
  std::uint64_t rx_gaps = 0;
  std::uint64_t forwarded = 0;  // datagrams sent, summed over destinations
  std::uint64_t dropped = 0;    // dropped on purpose, summed over destinations
  std::uint64_t tx_errors = 0;
  std::uint64_t rejected_peers = 0;  // datagrams from new sources when the table is full of static peers
  std::uint64_t evicted_peers = 0;   // dynamic peers forgotten to make room
  std::uint64_t from_self = 0;       // datagrams from the hub's own address (ignored: no loops)
};

class UdpBusHub {
 public:
  static constexpr int kSocketBufferBytes = 4 << 20;

  // Throws BusError naming the address and errno text when it cannot bind (or a static peer is
  // the hub's own address); std::invalid_argument
  // for a drop probability outside 0..1.
  explicit UdpBusHub(const HubOptions& options);
  // listen: "host:port" (port 0 = any free port).
  explicit UdpBusHub(std::string_view listen);
  ~UdpBusHub();
  UdpBusHub(const UdpBusHub&) = delete;
  UdpBusHub& operator=(const UdpBusHub&) = delete;

  // Waits up to timeout for a datagram, then handles every pending one (at most a few hundred,
  // so the caller's loop keeps running). Returns the number handled.
  std::size_t poll_once(std::chrono::nanoseconds timeout);

  void add_static_peer(const HostPort& peer);
  void set_drop_probability(double p);

  const std::string& address() const noexcept { return address_; }  // "127.0.0.1:29536"
  std::uint16_t port() const noexcept { return port_; }
  int fd() const noexcept { return fd_; }
  std::size_t peer_count() const noexcept { return peers_.size(); }
  std::vector<HubPeerStats> peer_stats() const;
  // nullptr when no peer has that address ("127.0.0.1:40001").
  const HubPeerStats* find_peer(std::string_view address) const noexcept;
  const HubTotals& totals() const noexcept { return totals_; }
  // One line per peer and a totals line, for --stats.
  std::string stats_report() const;

 private:
  struct Peer {
    sockaddr_in addr{};
    HubPeerStats stats;
    std::int64_t last_heard_ns = 0;
    bool has_rx_seq = false;
    std::uint8_t rx_expected_seq = 0;
    std::uint8_t tx_seq = 0;
  };
  Peer* find_or_add(const sockaddr_in& from);
  void handle(std::size_t size, const sockaddr_in& from);

  int fd_ = -1;
  sockaddr_in self_{};
  std::string address_;
  std::uint16_t port_ = 0;
  std::size_t max_peers_;
  double drop_probability_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::vector<Peer> peers_;
  HubTotals totals_;
  std::unique_ptr<std::uint8_t[]> buffer_;
};

}  // namespace exc::hal
