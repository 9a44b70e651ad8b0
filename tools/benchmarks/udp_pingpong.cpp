// The transport's floor for the UDP bus: a bare UDP ping-pong between two processes on
// 127.0.0.1, each waiting as our ports wait (ppoll on the socket, then a non-blocking recv), with
// no hub, no codec and no work. Prints round-trip quantiles in ns as JSON on stdout. A lockstep
// period on the UDP bus is two of these round trips (controller -> hub -> plant -> hub ->
// controller), so this divided into a period's wall time says what is ours.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include "tools/common/cli_checks.hpp"

namespace {

long long now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int bound_socket(sockaddr_in& addr) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  addr = {};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) < 0)
    throw std::runtime_error(std::string("bind: ") + std::strerror(errno));
  return fd;
}

// Waits as UdpBusPort::wait_readable does (ppoll), then takes one datagram without blocking.
bool receive(int fd, std::vector<unsigned char>& buf) {
  pollfd p{fd, POLLIN, 0};
  timespec limit{5, 0};
  if (::ppoll(&p, 1, &limit, nullptr) <= 0) return false;
  return ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT) >= 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "A bare UDP ping-pong between two processes on 127.0.0.1 (ppoll + recv, as the bus ports wait): the\n"
      "transport's floor for the UDP bus. Prints the round trip's quantiles in ns as JSON on stdout.");
  long round_trips = 20000;
  std::size_t bytes = 200;
  app.add_option("-n,--round-trips", round_trips, "Round trips to time (after 1000 not timed)")
      ->check(CLI::Range(100L, 100000000L))
      ->capture_default_str();
  app.add_option("-b,--bytes", bytes, "Datagram size (a period's batch of frames is 100-400 bytes)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{65000}))
      ->capture_default_str();
  EXC_CLI_PARSE(app, argc, argv);
  try {
    sockaddr_in a{}, b{};
    const int fa = bound_socket(a), fb = bound_socket(b);
    if (::connect(fa, reinterpret_cast<sockaddr*>(&b), sizeof b) < 0 || ::connect(fb, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0)
      throw std::runtime_error(std::string("connect: ") + std::strerror(errno));
    const long warm = 1000, total = warm + round_trips;
    const pid_t child = ::fork();
    if (child < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
    std::vector<unsigned char> buf(bytes);
    if (child == 0) {  // the echo
      for (long i = 0; i < total; ++i) {
        if (!receive(fb, buf)) _exit(1);
        if (::send(fb, buf.data(), bytes, 0) < 0) _exit(1);
      }
      _exit(0);
    }
    std::vector<long long> rtt;
    rtt.reserve(static_cast<std::size_t>(round_trips));
    for (long i = 0; i < total; ++i) {
      const long long t0 = now_ns();
      if (::send(fa, buf.data(), bytes, 0) < 0 || !receive(fa, buf)) throw std::runtime_error("no echo within 5 s");
      if (i >= warm) rtt.push_back(now_ns() - t0);
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    std::sort(rtt.begin(), rtt.end());
    auto at = [&](double q) { return rtt[static_cast<std::size_t>(q * static_cast<double>(rtt.size() - 1))]; };
    nlohmann::json j = {{"round_trips", round_trips}, {"bytes", bytes},          {"rtt_p50_ns", at(0.5)},
                        {"rtt_p99_ns", at(0.99)},      {"rtt_max_ns", rtt.back()}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "udp_pingpong: %s\n", e.what());
    return 1;
  }
}
