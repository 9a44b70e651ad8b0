#include "sim/lockstep/signal_activity.hpp"

#include <cmath>
#include <complex>
#include <cstddef>

#include <unsupported/Eigen/FFT>

namespace exc {

double power_above(const std::vector<double>& x, double dt, double f_c) {
  const std::size_t n = x.size();
  if (n < 2) return 0.0;
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);  // bins 0 .. n/2; the others are their conjugates
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, x);
  const double df = 1.0 / (static_cast<double>(n) * dt);
  double sum = 0.0;
  for (std::size_t m = 1; m < spectrum.size(); ++m) {
    if (!(static_cast<double>(m) * df > f_c)) continue;
    // Every bin but the Nyquist one (even n) stands for itself and its mirror at n - m.
    const double mirrors = (n % 2 == 0 && m == n / 2) ? 1.0 : 2.0;
    sum += mirrors * std::norm(spectrum[m]);
  }
  return sum / (static_cast<double>(n) * static_cast<double>(n));
}

double total_variation_per_s(const std::vector<double>& x, double dt) {
  if (x.size() < 2) return 0.0;
  double travel = 0.0;
  for (std::size_t k = 1; k < x.size(); ++k) travel += std::abs(x[k] - x[k - 1]);
  return travel / (static_cast<double>(x.size() - 1) * dt);
}

}  // namespace exc
