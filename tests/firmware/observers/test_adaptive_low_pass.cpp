// The adaptive low-pass of eq. (O5) (firmware/observers/adaptive_low_pass.hpp): without a slope it
// is the first-order low-pass, sample for sample against the closed form of its step response; on
// a ramp its cutoff and lag settle where the fixed point of (O5) puts them (derived below); white
// noise is filtered as a first-order low-pass at the cutoff it raises, and a step passes many
// times faster than through the filter at f_min.
#include "firmware/observers/adaptive_low_pass.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using exc::Vec3;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;

TEST(AdaptiveLowPass, TheStepOfCutoffFIsTheFirstOrderLowPasssOne) {
  for (double f : {0.5, 3.0, 50.0, 400.0}) {
    const double w = 2 * kPi * f * kDt;
    EXPECT_NEAR(exc::low_pass_step(f, kDt), w / (1 + w), 1e-15) << f;  // dt / (tau + dt), tau = 1 / (2 pi f)
  }
}

TEST(AdaptiveLowPass, WithoutASlopeItFollowsAStepAsTheFirstOrderLowPass) {
  exc::AdaptiveLowPass3 lp({5.0, 0.0, 10.0}, kDt);
  EXPECT_EQ(lp.step(Vec3(0.0, 1.0, -2.0)), Vec3(0.0, 1.0, -2.0)) << "the first sample passes";
  const double a = exc::low_pass_step(5.0, kDt);
  for (int k = 1; k <= 2000; ++k) {
    const Vec3 y = lp.step(Vec3(1.0, 1.0, 3.0));
    const double share = 1.0 - std::pow(1.0 - a, k);  // y_k = y_0 + (x - y_0)(1 - (1 - a)^k)
    ASSERT_NEAR(y[0], share, 1e-12) << k;
    ASSERT_NEAR(y[1], 1.0, 1e-15) << k;
    ASSERT_NEAR(y[2], -2.0 + 5.0 * share, 1e-11) << k;
    ASSERT_EQ(lp.cutoff_hz()[0], 5.0);
  }
}

// On a ramp x = R t the lag e = x - y settles. (O5a) reads r = R + e / dt; (O5d) maps the lag
// (R dt + e) to (1 - a) (R dt + e), so e = R dt (1 - a) / a = R / (2 pi f), hence r = R / a(f) and,
// with (O5c), f = f_min + s R (1 + 1 / (2 pi f dt)): the positive root of
// f^2 - (f_min + s R) f - s R / (2 pi dt) = 0.
TEST(AdaptiveLowPass, OnARampTheCutoffAndTheLagSettleAtTheFixedPoint) {
  const double f_min = 3.0, slope = 0.025, rates[] = {0.0, 40.0, 400.0, -4000.0};
  for (double rate : rates) {
    exc::AdaptiveLowPass3 lp({f_min, slope, 10.0}, kDt);
    Vec3 x = Vec3::Zero(), y = Vec3::Zero();
    for (int k = 0; k < 5000; ++k) {
      x = Vec3::Constant(rate * kDt * k);
      y = lp.step(x);
    }
    const double b = f_min + slope * std::abs(rate);
    const double f = 0.5 * (b + std::sqrt(b * b + 4 * slope * std::abs(rate) / (2 * kPi * kDt)));
    EXPECT_NEAR(lp.cutoff_hz()[0], f, 1e-9 * f) << rate;
    EXPECT_NEAR(x[0] - y[0], rate / (2 * kPi * f), 1e-9 * std::abs(rate) + 1e-15) << rate;
  }
}

double rise_time_90(exc::AdaptiveLowPass3& lp, double level) {
  for (int k = 1; k < 5000; ++k)
    if (lp.step(Vec3::Constant(level))[0] >= 0.9 * level) return k * kDt;
  return INFINITY;
}

// White noise (3 rad/s^2 rms, each sample its own): at slope 0 the output's rms is the first-order
// low-pass's, sqrt(a / (2 - a)) of the input's (the variance of y_k = (1 - a) y_{k-1} + a x_k). With
// the slope the noise raises the cutoff by its own rate, so more passes than at f_min, but still
// under a third of the input. A step of 300 rad/s^2 (a wrench step's jump of d) passes many times
// faster than through the filter at f_min: what the slope is for.
TEST(AdaptiveLowPass, OnNoiseItPassesMoreThanAtFMinAndAStepManyTimesFaster) {
  const exc::AdaptiveLowPassConfig adaptive{3.0, 0.025, 10.0}, fixed{3.0, 0.0, 10.0};
  exc::AdaptiveLowPass3 a(adaptive, kDt), b(fixed, kDt);
  std::mt19937 gen(1);
  const double sigma = 3.0;
  std::normal_distribution<double> noise(0.0, sigma);
  double sq_a = 0, sq_b = 0, cutoff = 0;
  const int n = 200000, skip = 2000;
  for (int k = 0; k < n; ++k) {
    const Vec3 x = Vec3::Constant(noise(gen));
    const double ya = a.step(x)[0], yb = b.step(x)[0];
    if (k >= skip) sq_a += ya * ya, sq_b += yb * yb, cutoff += a.cutoff_hz()[0];
  }
  const double m = n - skip, rms_a = std::sqrt(sq_a / m), rms_b = std::sqrt(sq_b / m);
  const double a0 = exc::low_pass_step(3.0, kDt), fixed_rms = sigma * std::sqrt(a0 / (2 - a0));
  std::printf("noise %.1f rms in: out %.3f at slope 0 (closed form %.3f), %.3f adaptive (mean cutoff %.1f Hz)\n", sigma,
              rms_b, fixed_rms, rms_a, cutoff / m);
  EXPECT_NEAR(rms_b, fixed_rms, 0.05 * fixed_rms);
  EXPECT_GT(rms_a, rms_b);
  EXPECT_LT(rms_a, sigma / 3);
  exc::AdaptiveLowPass3 step_a(adaptive, kDt), step_b(fixed, kDt);
  step_a.step(Vec3::Zero());
  step_b.step(Vec3::Zero());
  const double t_a = rise_time_90(step_a, 300.0), t_b = rise_time_90(step_b, 300.0);
  std::printf("300 rad/s^2 step, 90 %% rise: %.1f ms (adaptive), %.1f ms (3 Hz fixed)\n", t_a * 1e3, t_b * 1e3);
  EXPECT_LT(t_a, 0.1 * t_b);
}

TEST(AdaptiveLowPass, AResetMakesTheNextSampleTheFirst) {
  exc::AdaptiveLowPass3 lp({3.0, 0.025, 10.0}, kDt);
  for (int k = 0; k < 10; ++k) lp.step(Vec3::Constant(k));
  lp.reset();
  EXPECT_EQ(lp.step(Vec3(7.0, 8.0, 9.0)), Vec3(7.0, 8.0, 9.0));
  EXPECT_EQ(lp.cutoff_hz(), Vec3::Constant(3.0));
}

}  // namespace
