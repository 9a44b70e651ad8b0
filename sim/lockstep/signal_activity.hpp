#pragma once
// How busy an actuator signal is: the run summary's spool activity and force ripple
// (docs/output_format.md defines them). Bench code: allocates, not for the loop.
#include <vector>

namespace exc {

// The mean square of the part of x above f_c (Hz), x sampled every dt seconds: by Parseval,
// (1/N^2) times the sum of |X_m|^2 over the DFT bins whose frequency |f_m| exceeds f_c, both
// halves of the spectrum. 0 for fewer than two samples. Cost: one FFT of N (kissfft via Eigen).
double power_above(const std::vector<double>& x, double dt, double f_c);

// The sum of |x_k - x_(k-1)| divided by the time it spans, (N - 1) dt: how far the signal travels
// per second (units of x per second). 0 for fewer than two samples.
double total_variation_per_s(const std::vector<double>& x, double dt);

}  // namespace exc
