#include "reduced_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "circuit/data_dir.h"
#include "clump.h"
#include "materials.h"
#include "rng.h"

namespace seedsim::dem {

namespace {
constexpr int kTransientCycles = 40;
// Share of the momentum withheld by the post-impact dip that arrives in the
// late hump; the rest goes into the landing impulse (through the balance
// factor). Structural constant read off the DEM waveforms (thick beds, 11 Hz).
constexpr double kHumpShare = 0.35;
constexpr double kTwoPi = 2 * kPi;

struct Event {
  double t_land;    // s (undelayed), impulse time
  double impulse;   // N s (before the balance factor)
  double t_off;     // s, end of the contact phase that follows (== t_land if none)
};

// Completely inelastic bouncing ball, in phase φ = ωt. Returns events whose
// landing lies in [φ_from, φ_to).
std::vector<Event> Bounce(double gamma, double omega, double amp, double mass, double phi_to) {
  std::vector<Event> ev;
  const double s_off = 1.0 / gamma;  // take-off when sin φ ≥ 1/Γ
  if (gamma <= 1.0) return ev;       // never leaves: caller handles pure contact
  const double asin_off = std::asin(s_off);
  // First take-off from rest (vibration starts at φ = 0, bed at rest on the plate).
  double phi0 = asin_off;
  const double dth = kTwoPi / 2000;
  while (phi0 < phi_to) {
    const double s0 = std::sin(phi0), c0 = std::cos(phi0);
    auto h = [&](double th) { return s0 + th * c0 - th * th / (2 * gamma) - std::sin(phi0 + th); };
    double a = 0, b = dth;
    // Skip the double/triple root at θ = 0: march until h > 0 once, then to the sign change.
    while (h(b) <= 0 && b < 4 * dth) {
      a = b;
      b += dth;
    }
    while (h(b) > 0) {
      a = b;
      b += dth;
      if (b > 1e4) throw std::runtime_error("reduced model: no landing found");
    }
    for (int k = 0; k < 60; ++k) {
      const double m = 0.5 * (a + b);
      (h(m) > 0 ? a : b) = m;
    }
    const double th = b;
    const double phl = phi0 + th;
    const double v = c0 - th / gamma - std::cos(phl);  // ball minus plate, units A ω (< 0)
    Event e;
    e.t_land = phl / omega;
    e.impulse = mass * amp * omega * std::fabs(v);
    // Contact after landing?
    double phm = std::fmod(phl, kTwoPi);
    double next_off;
    if (std::sin(phl) >= s_off && phm >= asin_off && phm <= kPi - asin_off) {
      next_off = phl;  // leaves at once
    } else {
      // next φ ≥ phl with φ mod 2π = asin_off
      const double base = phl - phm;
      next_off = base + asin_off;
      if (next_off <= phl) next_off += kTwoPi;
    }
    e.t_off = next_off / omega;
    ev.push_back(e);
    phi0 = next_off;
  }
  return ev;
}

// Adds ∫ f over [a, b) into sample bins of width 1/R starting at t0, using the
// antiderivative F (so bins get exact integrals).
template <class Anti>
void AddSegment(std::vector<double>& bins, double t0, double R, double a, double b, Anti F) {
  const double ua = (a - t0) * R, ub = (b - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long k1 = std::min<long>(static_cast<long>(bins.size()) - 1, static_cast<long>(std::floor(ub)));
  double prev_t = std::max(a, t0 + k0 / R), prev = F(prev_t);  // each boundary evaluated once
  for (long k = k0; k <= k1; ++k) {
    const double hi = std::min(b, t0 + (k + 1) / R);
    if (hi > prev_t) {
      const double v = F(hi);
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
  }
}

}  // namespace

double Gamma(double freq_hz, double amp_m) {
  const double w = kTwoPi * freq_hz;
  return amp_m * w * w / kGravity;
}

ReducedShape ReducedParams::Shape(int seed_type, double gamma, double kappa) const {
  const int s = seed_type == 2 ? 1 : 0;
  const double x = gamma - 2, y = kappa - 1;
  const double basis[5] = {1, x, y, x * x, x * y};
  ReducedShape r;
  r.delay_s = r.width_s = 0;
  r.dip = r.recover_s = 0;
  for (int k = 0; k < 5; ++k) {
    r.delay_s += delay_coef[s][k] * basis[k];
    r.width_s += width_coef[s][k] * basis[k];
    r.dip += dip_coef[s][k] * basis[k];
    r.recover_s += recover_coef[s][k] * basis[k];
  }
  r.width_s = std::clamp(r.width_s, 0.1e-3, 10e-3);
  r.delay_s = std::clamp(r.delay_s, -5e-3, 20e-3);
  r.dip = std::clamp(r.dip, 0.0, 0.95);
  r.recover_s = std::clamp(r.recover_s, 0.2e-3, 30e-3);
  r.scatter = scatter[s];
  return r;
}

ForceWaveform RunReducedShape(const ForceRequest& req, const ReducedShape& shape) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (req.seed_type != 1 && req.seed_type != 2) throw std::invalid_argument("seed type must be 1 or 2");
  if (!(req.freq_hz > 0 && req.amp_m >= 0 && req.sma_g_cm2 > 0 && req.duration_s > 0))
    throw std::invalid_argument("reduced model: f, A, SMA and duration must be positive");
  if (!(req.sample_hz >= 1e3 && req.sample_hz <= 1e6)) throw std::invalid_argument("sample rate out of range");
  ForceWaveform out;
  out.model = "reduced";
  const int n = SeedCount(req.seed_type, req.sma_g_cm2, req.patch_m);
  const double M = n * SeedType(req.seed_type).Mass();
  const double W = M * kGravity;
  const double omega = kTwoPi * req.freq_hz, A = req.amp_m;
  const double gamma = Gamma(req.freq_hz, A);
  const double T = 1.0 / req.freq_hz;
  const double R = req.sample_hz;
  // Written window: starts after kTransientCycles cycles of the model.
  const double t0 = kTransientCycles * T;
  const int whole = static_cast<int>(std::floor(req.duration_s * req.freq_hz + 1e-9));
  const long nsamp = static_cast<long>(std::ceil(req.duration_s * R - 1e-9));  // rounded up to whole samples
  const double t_end = t0 + nsamp / R;
  const double t_whole = t0 + std::max(whole, 0) * T;
  std::vector<double> contact(nsamp, 0.0), pulses(nsamp, 0.0);
  auto contact_anti = [&](double t) { return W * (t + gamma * std::cos(omega * t) / omega); };
  double C = 0, P = 0;  // over the whole-cycle window
  const double delay = shape.delay_s, width = shape.width_s;
  std::vector<double> pulse_t, pulse_w, pulse_j;
  if (gamma <= 1.0) {
    AddSegment(contact, t0, R, t0, t_end, contact_anti);
    C = contact_anti(t_whole) - contact_anti(t0);
  } else {
    const std::vector<Event> ev = Bounce(gamma, omega, A, M, omega * (t_end + 2 * T + delay));
    Rng rng(req.seed ^ 0x5EEDF0CEull);
    for (size_t k = 0; k < ev.size(); ++k) {
      const Event& e = ev[k];
      double xi = rng.Normal();
      xi = std::clamp(xi, -2.5, 2.5);
      const double wk = width * std::max(0.3, 1 + shape.scatter * xi);
      const double tl = e.t_land + delay;
      if (e.t_off > tl) {
        AddSegment(contact, t0, R, tl, e.t_off, contact_anti);
        const double a = std::max(tl, t0), b = std::min(e.t_off, t_whole);
        if (b > a) C += contact_anti(b) - contact_anti(a);
        // Post-impact dip: the in-contact force is reduced by
        // d (1 − (t − tl)/τ) W (1 − Γ sin ωt) over [tl, tl + τ]; kHumpShare of
        // that momentum arrives later as a half-sine hump over [tl + τ/2, tl + 3τ/2]
        // (the upper, dilated part of the bed landing after the bottom), the
        // rest with the landing impulse.
        const double d = shape.dip, tau = shape.recover_s;
        if (d > 0) {
          const double de = std::min(e.t_off, tl + tau);
          auto dip_anti = [&](double t) {
            const double sd = t - tl;
            return W * d * ((t - sd * sd / (2 * tau)) +
                            gamma * ((1 - sd / tau) * std::cos(omega * t) / omega + std::sin(omega * t) / (omega * omega * tau)));
          };
          AddSegment(contact, t0, R, tl, de, [&](double t) { return -dip_anti(t); });
          const double da = std::max(tl, t0), db = std::min(de, t_whole);
          if (db > da) C -= dip_anti(db) - dip_anti(da);
          const double jh = kHumpShare * (dip_anti(de) - dip_anti(tl));
          const double h0 = tl + 0.5 * tau;
          auto hump_anti = [&](double t) {
            const double u = std::clamp((t - h0) / tau, 0.0, 1.0);
            return jh * 0.5 * (1 - std::cos(kPi * u));
          };
          AddSegment(contact, t0, R, h0, h0 + tau, hump_anti);
          C += hump_anti(t_whole) - hump_anti(t0);
        }
      }
      pulse_t.push_back(tl);
      pulse_w.push_back(wk);
      pulse_j.push_back(e.impulse);
      // Share of this pulse inside the whole-cycle window.
      auto cdf = [&](double t) {
        const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
        return 0.5 * (1 - std::cos(kPi * u));
      };
      P += e.impulse * (cdf(t_whole) - cdf(t0));
    }
  }
  double factor = 1;
  if (whole > 0 && P > 0) factor = (W * (t_whole - t0) - C) / P;
  out.range_note.clear();
  for (size_t k = 0; k < pulse_t.size(); ++k) {
    const double tl = pulse_t[k], wk = pulse_w[k], J = pulse_j[k] * factor;
    if (tl + wk < t0 || tl > t_end) continue;
    AddSegment(pulses, t0, R, tl, tl + wk, [&](double t) {
      const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
      return J * 0.5 * (1 - std::cos(kPi * u));
    });
  }
  out.sample_hz = R;
  out.force_n.resize(nsamp);
  out.t_s.resize(nsamp);
  out.floor_z_m.resize(nsamp);
  // Tray position by a rotation recurrence, re-synchronised every 1024 samples.
  const double cs = std::cos(omega / R), sn = std::sin(omega / R);
  double zs = 0, zc = 1;
  for (long k = 0; k < nsamp; ++k) {
    out.force_n[k] = (contact[k] + pulses[k]) * R;
    out.t_s[k] = (k + 0.5) / R;
    if ((k & 1023) == 0) {
      zs = std::sin(omega * (out.t_s[k] + t0));
      zc = std::cos(omega * (out.t_s[k] + t0));
    } else {
      const double ns = zs * cs + zc * sn;
      zc = zc * cs - zs * sn;
      zs = ns;
    }
    out.floor_z_m[k] = A * zs;
  }
  out.seed_count = n;
  out.seed_mass_kg = M;
  out.patch_area_m2 = req.patch_m * req.patch_m;
  out.weight_n = W;
  out.whole_cycles = whole;
  // Whole cycles: exact by construction. Shorter window: its own mean.
  if (whole > 0) {
    out.mean_force_n = (C + P * factor) / (t_whole - t0);
  } else {
    double s = 0;
    for (long k = 0; k < nsamp; ++k) s += out.force_n[k];
    out.mean_force_n = nsamp > 0 ? s / nsamp : W;
  }
  out.balance_factor = factor;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

ForceWaveform RunReducedModel(const ForceRequest& req, const ReducedParams& p) {
  const double gamma = Gamma(req.freq_hz, req.amp_m);
  const ReducedShape s = p.Shape(req.seed_type, gamma, req.sma_g_cm2);
  ForceWaveform w = RunReducedShape(req, s);
  std::ostringstream note;
  auto out_of = [&](const char* what, double v, double lo, double hi, const char* unit) {
    if (v < lo - 1e-12 || v > hi + 1e-12)
      note << (note.tellp() > 0 ? "; " : "") << what << " = " << v << (*unit ? " " : "") << unit
           << " outside the validated range [" << lo << ", " << hi << "]";
  };
  out_of("f", req.freq_hz, p.f_min, p.f_max, "Hz");
  out_of("A", req.amp_m * 1e3, p.a_min_m * 1e3, p.a_max_m * 1e3, "mm");
  out_of("SMA", req.sma_g_cm2, p.k_min, p.k_max, "g/cm^2");
  out_of("Gamma", gamma, 0.0, p.gamma_max, "");
  w.range_note = note.str();
  w.in_validated_range = w.range_note.empty();
  return w;
}

std::string DefaultReducedParamsPath() { return circuit::DataPath("models/reduced/params.json"); }

ReducedParams LoadReducedParams(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read reduced-model parameters " + path);
  nlohmann::json j;
  try {
    in >> j;
    ReducedParams p;
    p.model_version = j.at("model_version").get<int>();
    const auto& r = j.at("validated_range");
    p.f_min = r.at("f_hz")[0];
    p.f_max = r.at("f_hz")[1];
    p.a_min_m = r.at("amp_mm")[0].get<double>() * 1e-3;
    p.a_max_m = r.at("amp_mm")[1].get<double>() * 1e-3;
    p.k_min = r.at("sma_g_cm2")[0];
    p.k_max = r.at("sma_g_cm2")[1];
    p.gamma_max = r.at("gamma_max");
    for (int s = 0; s < 2; ++s) {
      const auto& e = j.at("seed_types").at(std::to_string(s + 1));
      for (int k = 0; k < 5; ++k) {
        p.delay_coef[s][k] = e.at("delay_ms")[k].get<double>() * 1e-3;
        p.width_coef[s][k] = e.at("width_ms")[k].get<double>() * 1e-3;
        p.dip_coef[s][k] = e.at("dip")[k].get<double>();
        p.recover_coef[s][k] = e.at("recover_ms")[k].get<double>() * 1e-3;
      }
      p.scatter[s] = e.at("width_scatter_rel");
    }
    p.source = path;
    return p;
  } catch (const std::exception& e) {
    throw std::runtime_error("bad reduced-model parameter file " + path + ": " + e.what());
  }
}

void SaveReducedParams(const ReducedParams& p, const std::string& path) {
  nlohmann::ordered_json j;
  j["model_version"] = p.model_version;
  j["basis"] = "p = c0 + c1 (G-2) + c2 (kappa-1) + c3 (G-2)^2 + c4 (G-2)(kappa-1); G = A(2 pi f)^2/g, kappa in g/cm^2";
  j["validated_range"] = {{"f_hz", {p.f_min, p.f_max}},
                          {"amp_mm", {p.a_min_m * 1e3, p.a_max_m * 1e3}},
                          {"sma_g_cm2", {p.k_min, p.k_max}},
                          {"gamma_max", p.gamma_max}};
  for (int s = 0; s < 2; ++s) {
    nlohmann::ordered_json e;
    std::vector<double> d(5), w(5), dp(5), rc(5);
    for (int k = 0; k < 5; ++k) {
      d[k] = p.delay_coef[s][k] * 1e3;
      w[k] = p.width_coef[s][k] * 1e3;
      dp[k] = p.dip_coef[s][k];
      rc[k] = p.recover_coef[s][k] * 1e3;
    }
    e["delay_ms"] = d;
    e["width_ms"] = w;
    e["dip"] = dp;
    e["recover_ms"] = rc;
    e["width_scatter_rel"] = p.scatter[s];
    j["seed_types"][std::to_string(s + 1)] = e;
  }
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << j.dump(2) << "\n";
}

ForceFeatures Features(const ForceWaveform& w, double f, int first_cycle) {
  ForceFeatures F;
  const int total = static_cast<int>(std::floor(w.force_n.size() / w.sample_hz * f + 1e-9));
  if (total - first_cycle < 1) throw std::invalid_argument("Features: not enough whole cycles");
  for (int k = 0; k <= 3; ++k) {
    const std::complex<double> c = Harmonic(w, f, k, first_cycle, total - first_cycle);
    F.h[k] = std::abs(c) / w.weight_n;
    F.phase[k] = std::arg(c);
  }
  // 2nd-order Butterworth 40 Hz low-pass; mean of the per-cycle maxima.
  const double R = w.sample_hz, K = std::tan(kPi * 40.0 / R), q = std::sqrt(2.0);
  const double nrm = 1.0 / (1 + q * K + K * K);
  const double b0 = K * K * nrm, a1 = 2 * (K * K - 1) * nrm, a2 = (1 - q * K + K * K) * nrm;
  double x1, x2, y1, y2;
  x1 = x2 = y1 = y2 = F.h[0] * w.weight_n;
  std::vector<double> cyc_max(total, -1e300);
  for (size_t n = 0; n < w.force_n.size(); ++n) {
    const double x = w.force_n[n];
    const double y = b0 * (x + 2 * x1 + x2) - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    const int c = static_cast<int>(std::floor((n + 0.5) / R * f));
    if (c < total) cyc_max[c] = std::max(cyc_max[c], y);
  }
  double s = 0;
  for (int c = first_cycle; c < total; ++c) s += cyc_max[c];
  F.lp_peak = s / (total - first_cycle) / w.weight_n;
  return F;
}

}  // namespace seedsim::dem
