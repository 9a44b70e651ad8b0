// The black box: the lock-free ring (order, full ring refused and counted, a producer and a
// consumer thread at once), the drain (everything written, a drain that cannot keep up loses
// frames visibly), and the recording port (both directions, monotonic stamps).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <span>
#include <cstdint>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "hal/blackbox_drain.hpp"
#include "firmware/blackbox/blackbox_ring.hpp"
#include "protocol/candump_log.hpp"
#include "hal/memory_bus.hpp"
#include "hal/recording_port.hpp"

namespace {

using exc::FrameDirection;
using exc::protocol::Frame;

Frame numbered(std::uint32_t n) {
  Frame f;
  f.id = 0x181;
  f.flags = exc::protocol::kFrameFd | exc::protocol::kFrameBrs;
  f.len = 8;
  for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(n >> (8 * i));
  f.timestamp_ns = static_cast<std::int64_t>(n) * 1000;
  return f;
}
std::uint32_t number_of(const Frame& f) {
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(i)]) << (8 * i);
  return n;
}

TEST(BlackBoxRing, KeepsOrderAcrossWrapAroundAndCountsWhatAFullRingRefuses) {
  auto ring = std::make_unique<exc::BlackBoxRing<8>>();
  exc::BlackBoxEntry e;
  EXPECT_FALSE(ring->pop(e));
  std::uint32_t next_in = 0, next_out = 0;
  for (int round = 0; round < 100; ++round) {  // 5 in, 5 out: wraps many times
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(ring->push(numbered(next_in++), FrameDirection::kSent));
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(ring->pop(e));
      EXPECT_EQ(number_of(e.frame), next_out++);
      EXPECT_EQ(e.direction, FrameDirection::kSent);
    }
  }
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring->push(numbered(1000u + static_cast<std::uint32_t>(i)), FrameDirection::kReceived));
  EXPECT_FALSE(ring->push(numbered(9999), FrameDirection::kReceived));
  EXPECT_FALSE(ring->push(numbered(9998), FrameDirection::kReceived));
  EXPECT_EQ(ring->dropped(), 2u);
  EXPECT_EQ(ring->pushed(), 508u);
  for (std::uint32_t i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring->pop(e));
    EXPECT_EQ(number_of(e.frame), 1000u + i);  // the refused ones are not in it
  }
  EXPECT_FALSE(ring->pop(e));
}

TEST(BlackBoxRing, AProducerAndAConsumerThreadLoseNothingButWhatIsCounted) {
  auto ring = std::make_unique<exc::BlackBoxRing<1024>>();
  constexpr std::uint32_t kFrames = 500000;
  std::atomic<bool> done{false};
  std::vector<std::uint32_t> got;
  got.reserve(kFrames);
  std::thread consumer([&] {
    exc::BlackBoxEntry e;
    for (;;) {
      const bool finished = done.load(std::memory_order_acquire);
      while (ring->pop(e)) got.push_back(number_of(e.frame));
      if (finished) return;
    }
  });
  std::uint64_t refused = 0;
  for (std::uint32_t i = 0; i < kFrames; ++i)
    if (!ring->push(numbered(i), FrameDirection::kReceived)) ++refused;
  done.store(true, std::memory_order_release);
  consumer.join();
  EXPECT_EQ(ring->dropped(), refused);
  EXPECT_EQ(got.size() + refused, kFrames);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_LT(got[i - 1], got[i]) << "order or duplicate at " << i;
  std::cout << kFrames << " frames: " << got.size() << " popped, " << refused << " refused by the full ring\n";
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> v;
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

TEST(BlackBoxDrain, WritesEveryFrameAsACandumpLineInOrder) {
  auto ring = std::make_unique<exc::BlackBoxRing<256>>();
  const std::string path = ::testing::TempDir() + "drain_all.log";
  exc::BlackBoxDrain<exc::BlackBoxRing<256>> drain(*ring, path, "vcan0", std::chrono::milliseconds(1));
  drain.start();
  // A producer faster than the drain: a refused frame is tried again (the test wants them all in
  // the file), and every refusal is counted.
  std::uint64_t refusals = 0;
  for (std::uint32_t i = 0; i < 5000; ++i) {
    while (!ring->push(numbered(i), FrameDirection::kReceived)) {
      ++refusals;
      std::this_thread::yield();
    }
  }
  const exc::BlackBoxCounts c = drain.stop();
  EXPECT_EQ(c.written, 5000u);
  EXPECT_EQ(c.dropped, refusals);
  EXPECT_EQ(c.recorded, 5000u + refusals);
  const auto records = exc::protocol::read_candump_file(path);
  ASSERT_EQ(records.size(), 5000u);
  for (std::uint32_t i = 0; i < 5000; ++i) {
    EXPECT_EQ(number_of(records[i].frame), i);
    EXPECT_EQ(records[i].frame.timestamp_ns, static_cast<std::int64_t>(i) * 1000);
    EXPECT_EQ(records[i].interface_name(), "vcan0");
  }
  EXPECT_EQ(lines_of(path)[1], "(0000000000.000001) vcan0 181##10100000000000000");
}

TEST(BlackBoxDrain, ADrainThatCannotKeepUpLosesFramesVisiblyNeverSilently) {
  auto ring = std::make_unique<exc::BlackBoxRing<64>>();
  const std::string path = ::testing::TempDir() + "drain_slow.log";
  exc::BlackBoxDrain<exc::BlackBoxRing<64>> drain(*ring, path, "vcan0");
  // Not started: the drain is stalled while the cycle records 1000 frames.
  for (std::uint32_t i = 0; i < 1000; ++i) ring->push(numbered(i), FrameDirection::kSent);
  const exc::BlackBoxCounts c = drain.stop();
  EXPECT_EQ(c.recorded, 1000u);
  EXPECT_EQ(c.written, 64u);
  EXPECT_EQ(c.dropped, 936u);
  EXPECT_EQ(c.written + c.dropped, c.recorded);
  EXPECT_EQ(lines_of(path).size(), 64u);
}

TEST(BlackBoxDrain, AFileThatCannotBeCreatedIsNamed) {
  auto ring = std::make_unique<exc::BlackBoxRing<8>>();
  try {
    exc::BlackBoxDrain<exc::BlackBoxRing<8>> drain(*ring, "/nonexistent/dir/bb.log", "vcan0");
    FAIL() << "opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/bb.log"), std::string::npos) << e.what();
  }
}

TEST(RecordingPort, RecordsBothDirectionsWithMonotonicStampsAndPassesFramesThrough) {
  exc::hal::MemoryBus bus;
  exc::hal::CanPort& a = bus.add_port("a");
  exc::hal::CanPort& b = bus.add_port("b");
  auto ring = std::make_unique<exc::BlackBoxRing<16>>();
  std::int64_t now = 5000;
  exc::RecordingPort<exc::BlackBoxRing<16>> rec(a, *ring, &now);
  EXPECT_EQ(rec.name(), a.name());

  ASSERT_EQ(rec.send(numbered(1)), exc::hal::SendResult::kOk);
  Frame f;
  ASSERT_TRUE(b.receive(f));
  EXPECT_EQ(number_of(f), 1u);  // passed through
  now = 3000;                   // the clock steps back: the log does not
  ASSERT_EQ(b.send(numbered(2)), exc::hal::SendResult::kOk);
  ASSERT_TRUE(rec.receive(f));
  EXPECT_EQ(number_of(f), 2u);
  EXPECT_FALSE(rec.receive(f));  // nothing pending: nothing recorded

  exc::BlackBoxEntry e;
  ASSERT_TRUE(ring->pop(e));
  EXPECT_EQ(e.direction, FrameDirection::kSent);
  EXPECT_EQ(number_of(e.frame), 1u);
  EXPECT_EQ(e.frame.timestamp_ns, 5000);
  ASSERT_TRUE(ring->pop(e));
  EXPECT_EQ(e.direction, FrameDirection::kReceived);
  EXPECT_EQ(number_of(e.frame), 2u);
  EXPECT_EQ(e.frame.timestamp_ns, 5000);
  EXPECT_FALSE(ring->pop(e));
  EXPECT_EQ(exc::hal::log_interface_name("socketcan:vcan0"), "vcan0");
  EXPECT_EQ(exc::hal::log_interface_name("udp:127.0.0.1:29536"), "udp0");
  EXPECT_EQ(exc::hal::log_interface_name(a.name()), "mem0");
}

// Counts how its user sends: a batch must reach the wrapped port as one batch.
class BatchCountingPort final : public exc::hal::CanPort {
 public:
  exc::hal::SendResult send(const Frame&) noexcept override {
    ++singles;
    return exc::hal::SendResult::kOk;
  }
  std::size_t send_batch(std::span<const Frame> frames) noexcept override {
    batches.emplace_back(frames.begin(), frames.end());
    return 1;  // one refused: the recorder passes the answer on
  }
  bool receive(Frame&) noexcept override { return false; }
  bool wait_readable(std::chrono::nanoseconds) noexcept override { return false; }
  const exc::hal::PortStats& stats() const noexcept override { return stats_; }
  const std::string& name() const noexcept override { return name_; }
  int singles = 0;
  std::vector<std::vector<Frame>> batches;

 private:
  exc::hal::PortStats stats_;
  std::string name_ = "counting";
};

TEST(RecordingPort, RecordsEveryFrameOfABatchAndPassesItOnAsOneBatch) {
  BatchCountingPort inner;
  auto ring = std::make_unique<exc::BlackBoxRing<16>>();
  std::int64_t now = 7000;
  exc::RecordingPort<exc::BlackBoxRing<16>> rec(inner, *ring, &now);
  const std::vector<Frame> batch = {numbered(1), numbered(2), numbered(3)};
  EXPECT_EQ(rec.send_batch(batch), 1u);
  EXPECT_EQ(inner.singles, 0);
  ASSERT_EQ(inner.batches.size(), 1u);
  ASSERT_EQ(inner.batches[0].size(), 3u);
  exc::BlackBoxEntry e;
  for (std::uint32_t n = 1; n <= 3; ++n) {
    EXPECT_EQ(number_of(inner.batches[0][n - 1]), n);
    ASSERT_TRUE(ring->pop(e));
    EXPECT_EQ(e.direction, FrameDirection::kSent);
    EXPECT_EQ(number_of(e.frame), n);
  }
  EXPECT_FALSE(ring->pop(e));
}

}  // namespace
