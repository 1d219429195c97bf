// seedsim::analysis — the periodic steady state of a linear system driven by a
// periodic, piecewise-linear input, computed from the system's frequency
// response (used by the split reading, circuit/split_reading.h).
//
// An input u(t) of period T given by M uniform samples u_j = u(j·T/M) and
// linear in between (what an EXTERNAL source feeds ngspice) has the Fourier
// coefficients
//     c_k = U_k · sinc²(π k / M),      U_k = (1/M) Σ_j u_j e^{−2πi jk/M},
// exactly, for every harmonic k (sinc x = sin x / x: the spectrum of the
// triangular interpolation kernel). A linear time-invariant system with
// frequency response H(f) answers in its periodic steady state with
//     y(t) = Σ_k H(k/T) c_k e^{2πi k t/T},
// which Synthesize evaluates at the M sample times by one inverse FFT. The
// harmonics at and above M/2 are left out: the caller's H must be negligible
// there (the chain's front end passes 1e-6 of its input at 5 kHz).
//
// InterpolateResponse fills H at many harmonics from a sparse sweep (ngspice
// `.ac dec`): natural cubic splines of ln|H| and of the unwrapped phase
// against ln f, which are smooth for the rational H of a lumped circuit.
//
// Thread-safety: PeriodicTransform owns its buffers and plans: one thread at
// a time per object; different objects may run concurrently (plans are made
// and destroyed under FftwPlannerLock).
#pragma once

#include <complex>
#include <vector>

namespace seedsim::analysis {

// A transfer function sampled at ascending frequencies (> 0), Hz.
struct FrequencyResponse {
  std::vector<double> freq_hz;
  std::vector<std::complex<double>> h;
};

// H at `f_hz` (each inside [freq_hz.front(), freq_hz.back()], else
// std::invalid_argument), interpolated as described above. Needs >= 3 nodes,
// none with H = 0.
std::vector<std::complex<double>> InterpolateResponse(const FrequencyResponse& r, const std::vector<double>& f_hz);

class PeriodicTransform {
 public:
  // `samples` = M >= 4 per period.
  explicit PeriodicTransform(int samples);
  ~PeriodicTransform();
  PeriodicTransform(const PeriodicTransform&) = delete;
  PeriodicTransform& operator=(const PeriodicTransform&) = delete;

  int samples() const { return m_; }
  // c_k for k = 0 .. M/2 of the piecewise-linear periodic input through the
  // samples u (size M), as defined above.
  std::vector<std::complex<double>> InputCoefficients(const std::vector<double>& u);
  // y_j = Σ_{|k| < M/2} Y_k e^{2πi jk/M}, Y_{−k} = conj(Y_k), at j = 0 .. M−1,
  // from Y_k for k = 0 .. y_k.size()−1 (< M/2; missing harmonics are 0).
  std::vector<double> Synthesize(const std::vector<std::complex<double>>& y_k);

 private:
  int m_;
  double* real_ = nullptr;
  void* spectrum_ = nullptr;  // fftw_complex[M/2 + 1]
  void* forward_ = nullptr;   // fftw_plan
  void* inverse_ = nullptr;   // fftw_plan
};

}  // namespace seedsim::analysis
