// The lockstep plant's operator pace (sim/lockstep/operator_pace.hpp): when it holds, exactly.
#include <gtest/gtest.h>

#include "sim/lockstep/operator_pace.hpp"

namespace exc {
namespace {

TEST(OperatorPace, NeverHoldsBeforeTheOperatorIsHeard) {
  OperatorPace p(100);
  for (std::uint64_t c = 0; c < 10'000; ++c) EXPECT_FALSE(p.must_hold(c));
}

TEST(OperatorPace, HoldsFromTheFirstPeriodPastTheSilence) {
  OperatorPace p(100);
  p.heard(5);
  EXPECT_FALSE(p.must_hold(105));  // 100 periods of silence: allowed
  EXPECT_TRUE(p.must_hold(106));
  p.heard(106);  // the operator again, at the held SYNC
  EXPECT_FALSE(p.must_hold(106));
  EXPECT_FALSE(p.must_hold(206));
  EXPECT_TRUE(p.must_hold(207));
  EXPECT_EQ(p.frames(), 2u);
}

TEST(OperatorPace, AGivenUpHoldStopsHoldingUntilHeardAgain) {
  OperatorPace p(100);
  p.heard(0);
  ASSERT_TRUE(p.must_hold(101));
  p.gave_up();
  for (std::uint64_t c = 101; c < 5'000; ++c) EXPECT_FALSE(p.must_hold(c));
  p.heard(5'000);
  EXPECT_TRUE(p.must_hold(5'101));
  EXPECT_EQ(p.given_up(), 1u);
}

TEST(OperatorPace, CountsHoldsAndTheLongest) {
  OperatorPace p(100);
  p.held(0.02);
  p.held(0.3);
  p.held(0.1);
  EXPECT_EQ(p.holds(), 3u);
  EXPECT_DOUBLE_EQ(p.longest_hold_s(), 0.3);
}

TEST(OperatorPace, ZeroSilenceNeverHolds) {
  OperatorPace p(0);
  p.heard(0);
  for (std::uint64_t c = 0; c < 1'000; ++c) EXPECT_FALSE(p.must_hold(c));
}

}  // namespace
}  // namespace exc
