// The spool-activity metrics of the run summary (sim/lockstep/signal_activity.hpp) against
// signals whose answer is known in closed form, and power_above against a DFT written out here.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include "sim/lockstep/signal_activity.hpp"

namespace {

using exc::power_above;
using exc::total_variation_per_s;

constexpr double kPi = std::numbers::pi;

// c + a1 sin(2 pi f1 t) + a2 cos(2 pi f2 t), n samples every dt.
std::vector<double> two_tones(std::size_t n, double dt, double c, double a1, double f1, double a2, double f2) {
  std::vector<double> x(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    x[k] = c + a1 * std::sin(2 * kPi * f1 * t) + a2 * std::cos(2 * kPi * f2 * t);
  }
  return x;
}

// (1/N^2) sum over |f_m| > f_c of |X_m|^2, with X_m = sum_k x_k exp(-2 pi i k m / N) summed directly.
double direct_power_above(const std::vector<double>& x, double dt, double f_c) {
  const std::size_t n = x.size();
  double sum = 0.0;
  for (std::size_t m = 0; m < n; ++m) {
    const std::size_t folded = std::min(m, n - m);  // bin m stands for frequency folded / (n dt)
    if (!(static_cast<double>(folded) / (static_cast<double>(n) * dt) > f_c)) continue;
    std::complex<double> X = 0.0;
    for (std::size_t k = 0; k < n; ++k)
      X += x[k] * std::polar(1.0, -2 * kPi * static_cast<double>(k * m % n) / static_cast<double>(n));
    sum += std::norm(X);
  }
  return sum / (static_cast<double>(n) * static_cast<double>(n));
}

// Two tones on whole bins of a 3 s window at 1 kHz: a tone of amplitude a has mean square a^2/2,
// the constant none above 0 Hz; so the power above a cut-off is the tones above it.
TEST(SignalActivity, PowerAboveACutOffIsTheTonesAboveIt) {
  const double dt = 1e-3;
  const auto x = two_tones(3000, dt, 0.7, 0.3, 10.0, 0.2, 50.0);
  EXPECT_NEAR(power_above(x, dt, 20.0), 0.2 * 0.2 / 2, 1e-12);
  EXPECT_NEAR(power_above(x, dt, 5.0), (0.3 * 0.3 + 0.2 * 0.2) / 2, 1e-12);
  EXPECT_NEAR(power_above(x, dt, 60.0), 0.0, 1e-12);
  EXPECT_NEAR(power_above(x, dt, 0.0), (0.3 * 0.3 + 0.2 * 0.2) / 2, 1e-12) << "the mean is not power above 0 Hz";
  // The Nyquist bin of an even length counts once: (-1)^k has mean square 1, all at 500 Hz.
  std::vector<double> alt(1000);
  for (std::size_t k = 0; k < alt.size(); ++k) alt[k] = k % 2 ? -1.0 : 1.0;
  EXPECT_NEAR(power_above(alt, dt, 499.0), 1.0, 1e-12);
}

TEST(SignalActivity, PowerAboveEqualsTheDirectDftOnNoiseOfOddAndEvenLength) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.1, 1.0);
  for (std::size_t n : {999u, 1000u, 1536u}) {
    SCOPED_TRACE(n);
    std::vector<double> x(n);
    for (double& v : x) v = noise(rng);
    for (double f_c : {0.0, 20.0, 123.4, 400.0}) {
      const double want = direct_power_above(x, 1e-3, f_c);
      EXPECT_NEAR(power_above(x, 1e-3, f_c), want, 1e-10 * (1.0 + want)) << "f_c " << f_c;
    }
  }
}

TEST(SignalActivity, TotalVariationIsTheTravelPerSecond) {
  // 0 -> 1 -> -1 -> 2: travel 1 + 2 + 3 = 6 over three steps of 0.5 s.
  EXPECT_DOUBLE_EQ(total_variation_per_s({0.0, 1.0, -1.0, 2.0}, 0.5), 4.0);
  // A 5 Hz triangle between -1 and 1 sampled on its corners' grid travels 4 per cycle: 20 per s.
  std::vector<double> tri;
  for (int k = 0; k <= 1000; ++k) {
    const int phase = k % 200;  // 200 samples of 1 ms a cycle
    tri.push_back(phase < 100 ? -1.0 + phase / 50.0 : 3.0 - phase / 50.0);
  }
  EXPECT_NEAR(total_variation_per_s(tri, 1e-3), 20.0, 1e-12);
  // A constant does not travel; too short a signal has nothing to say.
  EXPECT_EQ(total_variation_per_s(std::vector<double>(50, 0.3), 1e-3), 0.0);
  EXPECT_EQ(total_variation_per_s({1.0}, 1e-3), 0.0);
  EXPECT_EQ(power_above({1.0}, 1e-3, 20.0), 0.0);
  EXPECT_EQ(power_above({}, 1e-3, 20.0), 0.0);
}

}  // namespace
