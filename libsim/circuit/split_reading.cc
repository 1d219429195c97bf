#include "circuit/split_reading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "analysis/periodic_response.h"
#include "base/number_format.h"
#include "circuit/data_dir.h"

namespace seedsim::circuit {

namespace {

using cd = std::complex<double>;
using Clock = std::chrono::steady_clock;

std::string V(const std::string& node) { return "v(" + node + ")"; }

std::string Num(double v) { return base::FormatSignificant(v, 17); }

// The smallest 2^a 3^b 5^c 7^d >= n: a size FFTW transforms fast.
int NiceSize(int n) {
  for (int m = std::max(n, 1);; ++m) {
    int r = m;
    for (int p : {2, 3, 5, 7})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

spice::Engine::Options HalfEngineOptions() {
  spice::Engine::Options e;
  e.external_step_rel_tol = 0.0;  // the back end's steps follow the schedule, not the limiter
  return e;
}

void CheckOptions(const SplitOptions& o) {
  if (!(o.freq_hz > 0) || o.block_cycles < 2 || !(o.fine_max_step_s > 0) || !(o.coarse_max_step_s >= o.fine_max_step_s) ||
      o.window_lead_s < 0 || o.window_lag_s < 0 || o.ac_points_per_decade < 0 || !(o.max_harmonic_hz > 0) ||
      o.max_passes < 1 || !(o.reltol > 0))
    throw spice::SpiceError(spice::ErrorKind::kUsage, "bad split reading options", "", {});
}

// One step of x' = (u - x)/tau over [t0, t1] with u linear in between (exact).
double FirstOrderStep(double x, double t0, double t1, double u0, double u1, double tau) {
  const double h = t1 - t0;
  if (!(h > 0)) return x;
  const double slope_tau = (u1 - u0) / h * tau;
  return u1 - slope_tau + (x - u0 + slope_tau) * std::exp(-h / tau);
}

// x at time point `to` from x at time point `from` along (t, u).
double FirstOrderPropagate(const std::vector<double>& t, const std::vector<double>& u, double tau, double x,
                           std::size_t from, std::size_t to) {
  for (std::size_t i = from; i < to; ++i) x = FirstOrderStep(x, t[i], t[i + 1], u[i], u[i + 1], tau);
  return x;
}

std::size_t NearestIndex(const std::vector<double>& t, double at) {
  const auto it = std::lower_bound(t.begin(), t.end(), at);
  if (it == t.end()) return t.size() - 1;
  const std::size_t i = std::size_t(it - t.begin());
  return (i > 0 && at - t[i - 1] < t[i] - at) ? i - 1 : i;
}

std::map<std::string, double> StateAt(const spice::AnalysisResult& tran, std::size_t index) {
  std::map<std::string, double> state;
  for (const auto& vec : tran.vectors)
    if (vec.unit == "V" && !vec.is_complex && vec.real.size() > index) state[vec.name] = vec.real[index];
  return state;
}

// Fine windows in run time from the ideal detector's charging ranges (block
// sample indices): each range appears in the block (shifted by one cycle)
// and, if it lies in the block's last cycle, in the warm-up cycle too.
std::vector<spice::TranSpec::Window> FineWindows(const IdealDetector& det, double h_s, double period_s,
                                                 double block_s, const SplitOptions& o) {
  std::vector<spice::TranSpec::Window> w;
  const double run_s = period_s + block_s;
  auto add = [&](double from, double to) {
    from = std::max(0.0, from - o.window_lead_s);
    to = std::min(run_s, to + o.window_lag_s);
    if (to > from) w.push_back({from, to});
  };
  for (const auto& [a, b] : det.charging) {
    const double ta = a * h_s, tb = b * h_s;
    add(ta + period_s, tb + period_s);
    if (tb >= block_s - period_s) add(ta - (block_s - period_s), tb - (block_s - period_s));
  }
  std::sort(w.begin(), w.end(), [](const auto& x, const auto& y) { return x.from_s < y.from_s; });
  std::vector<spice::TranSpec::Window> merged;
  for (const auto& x : w) {
    if (!merged.empty() && x.from_s <= merged.back().to_s)
      merged.back().to_s = std::max(merged.back().to_s, x.to_s);
    else
      merged.push_back(x);
  }
  return merged;
}

}  // namespace

std::set<std::string> InstanceNames(spice::Engine& engine) {
  engine.Command("listing e");
  std::set<std::string> names;
  for (const std::string& line : engine.last_log()) {
    const std::size_t colon = line.find(" : ");
    if (colon == std::string::npos) continue;
    std::istringstream ss(line.substr(colon + 3));
    std::string name;
    ss >> name;
    if (name.empty() || name[0] == '.' || name[0] == '*') continue;
    for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
    names.insert(name);
  }
  return names;
}

IdealDetector IdealPeakDetector(const std::vector<double>& u, double dt_s, double tau_s, double ref_v,
                                double leak_v_per_s) {
  if (u.empty() || !(dt_s > 0) || !(tau_s > 0)) throw std::invalid_argument("IdealPeakDetector: bad inputs");
  IdealDetector d;
  d.hold_v.resize(u.size());
  const double decay = std::exp(-dt_s / tau_s);
  double h = *std::max_element(u.begin(), u.end());
  // Each pass starts where the last ended; the hold is refreshed at every
  // charge, so two or three passes reach the periodic solution.
  for (int pass = 0; pass < 8; ++pass) {
    const double start = h;
    d.charging.clear();
    int first = -1;
    for (std::size_t j = 0; j < u.size(); ++j) {
      const double held = ref_v + (h - ref_v) * decay - leak_v_per_s * dt_s;
      if (u[j] >= held) {
        h = u[j];
        if (first < 0) first = int(j);
      } else {
        h = held;
        if (first >= 0) d.charging.push_back({first, int(j) - 1});
        first = -1;
      }
      d.hold_v[j] = h;
    }
    if (first >= 0) d.charging.push_back({first, int(u.size()) - 1});
    if (std::fabs(h - start) <= 1e-12 * (1 + std::fabs(h))) break;
  }
  return d;
}

SplitChain::SplitChain(Options options)
    : options_(std::move(options)), front_(HalfEngineOptions()), back_(HalfEngineOptions()) {
  LoadFront();
  LoadBack({}, 1e-4);
  back_instances_ = InstanceNames(back_);
}

SplitChain::~SplitChain() = default;

void SplitChain::LoadFront() {
  front_.LoadCircuitFile(DataPath(options_.bench.frontend_netlist), options_.extra_netlist_lines);
  if (front_instances_.empty()) front_instances_ = InstanceNames(front_);
  applied_front_ = ApplyParams(front_, front_instances_);
}

void SplitChain::LoadBack(const std::map<std::string, double>& ic, double reltol) {
  std::vector<std::string> extra = options_.extra_netlist_lines;
  extra.insert(extra.begin(), ".options reltol=" + Num(reltol));
  for (const auto& [node, v] : ic) extra.push_back(".ic v(" + node + ")=" + Num(v));
  back_.LoadCircuitFile(DataPath(options_.bench.backend_netlist), extra);
  if (back_instances_.empty()) back_instances_ = InstanceNames(back_);
  applied_back_ = ApplyParams(back_, back_instances_);
}

// Order as Chain::ApplyParams: `alterparam` (with its `reset`) first, then
// models, then instances. An instance override goes where the instance is;
// model and subcircuit-parameter overrides go to every half that takes them
// (ngspice refuses a model or subcircuit the half does not have). Returns
// the names applied.
std::set<std::string> SplitChain::ApplyParams(spice::Engine& engine, const std::set<std::string>& instances) {
  std::set<std::string> applied;
  for (const auto& [name, value] : params_) {
    if (name.rfind("param:", 0) != 0) continue;
    try {
      engine.AlterParam(name.substr(6), value);
      applied.insert(name);
    } catch (const spice::SpiceError&) {
    }
  }
  for (const auto& [name, value] : params_) {
    if (name.rfind("model:", 0) != 0) continue;
    const std::string rest = name.substr(6);
    const auto colon = rest.find(':');
    if (colon == std::string::npos)
      throw spice::SpiceError(spice::ErrorKind::kUsage, "model override needs model:NAME:PARAM", name, {});
    try {
      engine.AlterModel(rest.substr(0, colon), rest.substr(colon + 1), value);
      applied.insert(name);
    } catch (const spice::SpiceError&) {
    }
  }
  for (const auto& [name, value] : params_) {
    if (name.rfind("param:", 0) == 0 || name.rfind("model:", 0) == 0) continue;
    std::string l = name;
    for (char& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (!instances.count(l)) continue;
    engine.Alter(name, value);
    applied.insert(name);
  }
  return applied;
}

void SplitChain::SetParams(const std::map<std::string, double>& params) {
  if (params == params_ && !params_key_.empty()) return;
  params_ = params;
  params_key_.clear();
  parts_.reset();
  LoadFront();
  LoadBack({}, 1e-4);
  for (const auto& [name, value] : params_)
    if (!applied_front_.count(name) && !applied_back_.count(name))
      throw spice::SpiceError(spice::ErrorKind::kUsage,
                              "override " + name + " names nothing in either half of the split bench", name, {});
  for (const auto& [name, value] : params_) params_key_ += name + "=" + Num(value) + ";";
  if (params_key_.empty()) params_key_ = "nominal";
}

const SplitChain::FrontEnd& SplitChain::FrontEndFor(double period_s, int harmonics, const SplitOptions& o) {
  if (params_key_.empty()) params_key_ = "nominal";
  const std::string key = params_key_ + "|" + Num(period_s) + "|" + std::to_string(harmonics) + "|" +
                          std::to_string(o.ac_points_per_decade) + "|" + Num(o.max_harmonic_hz);
  auto it = front_cache_.find(key);
  if (it != front_cache_.end()) return it->second;
  FrontEnd fe = ComputeFrontEnd(period_s, harmonics, o);
  if (front_cache_order_.size() >= 16) {
    front_cache_.erase(front_cache_order_.front());
    front_cache_order_.erase(front_cache_order_.begin());
  }
  front_cache_order_.push_back(key);
  return front_cache_.emplace(key, std::move(fe)).first->second;
}

SplitChain::FrontEnd SplitChain::ComputeFrontEnd(double period_s, int harmonics, const SplitOptions& o) {
  const auto start = Clock::now();
  const SplitBench& b = options_.bench;
  FrontEnd fe;
  fe.period_s = period_s;
  fe.harmonics = harmonics;
  std::vector<std::string> save = {V(b.bias_input_node), V(b.bias_ref_node), V(b.supply_node), V(b.coupling_ref)};
  for (const auto& g : b.guarded) save.push_back(V(g.node));
  const spice::AnalysisResult op = front_.Op(save);
  for (const auto& g : b.guarded) fe.nodes[g.node].v0 = op.at(V(g.node)).real.at(0);
  fe.vdd_v = op.at(V(b.supply_node)).real.at(0);
  fe.bias_input_v = op.at(V(b.bias_input_node)).real.at(0);
  fe.bias_ref_v = op.at(V(b.bias_ref_node)).real.at(0);
  fe.coupling_offset_v = op.at(V(b.coupling_ref)).real.at(0) - fe.bias_ref_v;
  const int k_max = std::max(1, harmonics);
  std::vector<double> f(static_cast<std::size_t>(k_max));
  for (int k = 1; k <= k_max; ++k) f[std::size_t(k - 1)] = k / period_s;
  std::vector<std::string> nodes;
  for (const auto& g : b.guarded) nodes.push_back(V(g.node));
  for (int source = 1; source <= 2; ++source) {
    front_.Alter(b.sensor1_source, "acmag", source == 1 ? 1.0 : 0.0);
    front_.Alter(b.sensor2_source, "acmag", source == 2 ? 1.0 : 0.0);
    const spice::AnalysisResult dc = front_.Ac({"lin", 1, 0.0, 0.0}, nodes);
    spice::AnalysisResult ac;
    if (o.ac_points_per_decade == 0) {
      ac = k_max > 1 ? front_.Ac({"lin", k_max, f.front(), f.back()}, nodes)
                     : front_.Ac({"lin", 1, f.front(), f.front()}, nodes);
    } else {
      // Past both ends by a few points: a natural spline is least accurate
      // next to its ends (analysis/periodic_response.h).
      const double step = std::pow(10.0, 1.0 / o.ac_points_per_decade);
      ac = front_.Ac({"dec", o.ac_points_per_decade, f.front() / std::pow(step, 3), f.back() * std::pow(step, 4)}, nodes);
    }
    const auto& freq = ac.vectors.front().real.empty() ? std::vector<double>() : ac.vectors.front().real;
    fe.ac_points += 1 + long(ac.vectors.front().size());
    for (const auto& g : b.guarded) {
      const spice::Vector& vec = ac.at(V(g.node));
      std::vector<cd> h = {dc.at(V(g.node)).complex.at(0)};
      if (o.ac_points_per_decade == 0) {
        h.insert(h.end(), vec.complex.begin(), vec.complex.end());
      } else {
        analysis::FrequencyResponse r;
        r.h = vec.complex;
        r.freq_hz.resize(r.h.size());
        // ngspice's frequency scale comes back complex (real part = f).
        for (std::size_t i = 0; i < r.h.size(); ++i)
          r.freq_hz[i] = freq.empty() ? ac.vectors.front().complex.at(i).real() : freq[i];
        const auto hk = analysis::InterpolateResponse(r, f);
        h.insert(h.end(), hk.begin(), hk.end());
      }
      (source == 1 ? fe.nodes[g.node].h1 : fe.nodes[g.node].h2) = std::move(h);
    }
  }
  front_.Alter(b.sensor1_source, "acmag", 1.0);
  front_.Alter(b.sensor2_source, "acmag", 0.0);
  for (const auto& g : b.guarded)
    fe.slew_rate_v_per_s.push_back(front_.DeviceParameter(g.slew_source, "gain") /
                                   front_.DeviceParameter(g.slew_capacitor, "capacitance"));
  fe.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return fe;
}

}  // namespace seedsim::circuit

namespace seedsim::circuit {

analysis::PeriodicTransform& SplitChain::Transform(int samples) {
  auto& t = transforms_[samples];
  if (!t) t = std::make_unique<analysis::PeriodicTransform>(samples);
  return *t;
}

namespace {

// The linearity guard's figures; fills the result's guard fields and swings.
// Returns the reason the front end is not linear, or "" if it is.
std::string Guard(const SplitBench& b, const SplitChain::FrontEnd& fe,
                  const std::map<std::string, std::vector<double>>& waves, double h_s, const SplitOptions& o,
                  ReadingResult& r) {
  std::string why;
  r.guard_margin_v = 1e300;
  r.guard_slew_fraction = 0.0;
  for (std::size_t i = 0; i < b.guarded.size(); ++i) {
    const std::string& node = b.guarded[i].node;
    const std::vector<double>& w = waves.at(node);
    const auto [mn, mx] = std::minmax_element(w.begin(), w.end());
    r.node_swing_v[node] = {*mn, *mx};
    const double margin = std::min(*mn, fe.vdd_v - *mx);
    double slew = 0.0;
    for (std::size_t j = 0; j < w.size(); ++j) slew = std::max(slew, std::fabs(w[(j + 1) % w.size()] - w[j]) / h_s);
    const double fraction = slew / fe.slew_rate_v_per_s.at(i);
    r.guard_margin_v = std::min(r.guard_margin_v, margin);
    r.guard_slew_fraction = std::max(r.guard_slew_fraction, fraction);
    char buf[200];
    if (margin < o.rail_margin_v && why.empty()) {
      std::snprintf(buf, sizeof buf, "%s comes within %.3g V of a rail (guard %.3g V)", node.c_str(), margin,
                    o.rail_margin_v);
      why = buf;
    }
    if (fraction > o.max_slew_fraction && why.empty()) {
      std::snprintf(buf, sizeof buf, "%s slews at %.3g of its op-amp's slew rate (guard %.3g)", node.c_str(), fraction,
                    o.max_slew_fraction);
      why = buf;
    }
  }
  return why;
}

}  // namespace

struct SplitChain::Pass {
  spice::AnalysisResult tran;
  double env_mean_v = 0.0, correction_v = 0.0, residual_v = 0.0;
  std::size_t block_start = 0, last_cycle_start = 0;  // time point indices (run times P and T)
  double cap_periodic_v = 0.0;                        // the copy's coupling capacitor at the block start
};

SplitChain::Pass SplitChain::RunBackend(const spice::Waveform& drive, const spice::TranSpec& spec,
                                        const std::map<std::string, double>& ic, double bias_input_v,
                                        const SplitOptions& o) {
  const SplitBench& b = options_.bench;
  LoadBack(ic, o.reltol);
  back_.Alter(b.bias_input_source, bias_input_v);
  back_.SetExternalSource(b.drive_source, drive);
  Pass p;
  p.tran = back_.Tran(spec, {});  // every vector: the complete state
  const double period = 1.0 / o.freq_hz, block = o.block_cycles * period;
  const auto& t = p.tran.at("time").real;
  p.block_start = NearestIndex(t, period);
  p.last_cycle_start = NearestIndex(t, block);
  p.env_mean_v = spice::TimeAverage(t, p.tran.at(V(b.envelope_node)).real, period, period + block);
  // The copy's coupling capacitor against its periodic value over the block.
  const double tau_c = Parts().tau_c_s, gain = Parts().gain_c;
  const auto& vin = p.tran.at(V(b.coupling_input)).real;
  const auto& vnode = p.tran.at(V(b.coupling_node)).real;
  const auto& vref = p.tran.at(V(b.coupling_ref)).real;
  std::vector<double> ts(t.begin() + std::ptrdiff_t(p.block_start), t.end()), drive_c(ts.size());
  for (std::size_t i = 0; i < ts.size(); ++i) drive_c[i] = vin[p.block_start + i] - vref[p.block_start + i];
  p.cap_periodic_v = FirstOrderPeriodicStart(ts, drive_c, tau_c);
  const double e0 = (vin[p.block_start] - vnode[p.block_start]) - p.cap_periodic_v;
  p.correction_v = gain * e0 * tau_c / block * (1.0 - std::exp(-block / tau_c));
  const auto& hold = p.tran.at(V(b.hold_node)).real;
  const auto& ref = p.tran.at(V(b.bias_ref_node)).real;
  p.residual_v = std::fabs(hold.back() - hold[p.block_start]) / o.block_cycles +
                 std::fabs(ref.back() - ref[p.block_start]);
  return p;
}

const SplitChain::BackParts& SplitChain::Parts() {
  if (parts_) return *parts_;
  const SplitBench& b = options_.bench;
  auto value = [&](const std::string& part, const char* param) { return back_.DeviceParameter(part, param); };
  BackParts p;
  p.rd = value(b.hold_resistor, "resistance");
  p.ch = value(b.hold_capacitor, "capacitance");
  p.leak_v_per_s = value(b.hold_diode_model, "is") / p.ch;
  const double rb1 = value(b.divider_top, "resistance"), rb2 = value(b.divider_bottom, "resistance");
  p.r_th = rb1 * rb2 / (rb1 + rb2);
  p.tau_ref_s = p.r_th * value(b.divider_capacitor, "capacitance");
  p.rin = value(b.coupling_resistor, "resistance");
  p.tau_c_s = p.rin * value(b.coupling_capacitor, "capacitance");
  p.gain_c = value(b.bias_feedback_resistor, "resistance") / p.rin;
  p.tau_rc_s = value(b.rc_resistor, "resistance") * value(b.rc_capacitor, "capacitance");
  parts_ = std::make_unique<BackParts>(p);
  return *parts_;
}

namespace {

// The periodic state at sample 0 of x' = (u - x)/tau for u given at uniform
// steps h over one period (u linear in between, wrapping to u[0]).
double UniformPeriodicStart(const std::vector<double>& u, double h, double tau, std::size_t first) {
  const std::size_t m = u.size();
  const double e = std::exp(-h / tau), g = tau / h * (1 - e);  // x1 = e x0 + (g - e) u0 + (1 - g) u1
  double x = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    const double u0 = u[(first + j) % m], u1 = u[(first + j + 1) % m];
    x = e * x + (g - e) * u0 + (1 - g) * u1;
  }
  return x / (1 - std::exp(-h * double(m) / tau));
}

}  // namespace

ReadingResult SplitChain::Measure(const spice::Waveform& s1, const spice::Waveform& s2, const SplitOptions& o) {
  CheckOptions(o);
  const auto start = Clock::now();
  const SplitBench& b = options_.bench;
  const double period = 1.0 / o.freq_hz, block = o.block_cycles * period;
  if (!(s1.dt_s > 0) || s1.end_s() + s1.dt_s < block || s2.end_s() + s2.dt_s < block)
    throw spice::SpiceError(spice::ErrorKind::kUsage, "sensor waveforms end before the block does", "", {});
  // The inputs on a grid at least as fine as their samples; the drive and
  // the guarded nodes synthesized on the drive grid.
  const int m_in = o.block_cycles * NiceSize(int(std::ceil(period / s1.dt_s - 1e-9)));
  const int per_cycle = NiceSize(int(std::ceil(period / o.drive_step_s - 1e-9)));
  const int m = o.block_cycles * per_cycle;
  const double h = block / m, h_in = block / m_in;
  const int k_max = std::max(1, std::min({m / 2 - 1, m_in / 2 - 1, int(std::floor(o.max_harmonic_hz * block + 1e-9))}));
  std::vector<double> u1(static_cast<std::size_t>(m_in)), u2(static_cast<std::size_t>(m_in));
  for (int j = 0; j < m_in; ++j) {
    u1[std::size_t(j)] = s1.At(j * h_in);
    u2[std::size_t(j)] = s2.At(j * h_in);
  }
  const FrontEnd& fe = FrontEndFor(block, k_max, o);
  auto& in_tr = Transform(m_in);
  const auto c1 = in_tr.InputCoefficients(u1), c2 = in_tr.InputCoefficients(u2);
  std::map<std::string, std::vector<double>> waves;
  auto& out_tr = Transform(m);
  for (const auto& [node, n] : fe.nodes) {
    std::vector<cd> y(n.h1.size());
    for (std::size_t k = 0; k < y.size(); ++k) y[k] = n.h1[k] * c1[k] + n.h2[k] * c2[k];
    std::vector<double> w = out_tr.Synthesize(y);
    for (double& v : w) v += n.v0;
    waves[node] = std::move(w);
  }
  ReadingResult r;
  r.ac_points = fe.ac_points;
  const std::string why = Guard(b, fe, waves, h, o, r);
  if (!why.empty()) {
    r.reading_path = "shooting";
    r.path_note = "the split reading's linearity guard: " + why;
    r.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    return r;
  }
  r.reading_path = "split";
  MeasureBackend(waves.at(b.drive_node), fe, h, per_cycle, o, r);
  r.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

void SplitChain::MeasureBackend(const std::vector<double>& drive_v, const FrontEnd& fe, double h, int per_cycle,
                                const SplitOptions& o, ReadingResult& r) {
  const SplitBench& b = options_.bench;
  const BackParts& parts = Parts();
  const int m = int(drive_v.size());
  const double period = 1.0 / o.freq_hz, block = o.block_cycles * period;
  // The ideal detector (hold estimate, charging windows) against the loaded
  // reference, whose mean follows the detector's mean discharge current.
  double vref = fe.bias_ref_v;
  IdealDetector det;
  for (int it = 0; it < 2; ++it) {
    det = IdealPeakDetector(drive_v, h, parts.rd * parts.ch, vref, parts.leak_v_per_s);
    double mean_i = 0.0;
    for (double hv : det.hold_v) mean_i += (hv - vref) / parts.rd / m;
    vref = fe.bias_ref_v + mean_i * parts.r_th;
  }
  const std::size_t shift = std::size_t(m - per_cycle);  // block sample at run time 0 (the warm-up cycle)
  std::vector<double> ref_drive(det.hold_v.size());
  for (std::size_t j = 0; j < ref_drive.size(); ++j)
    ref_drive[j] = fe.bias_ref_v + (det.hold_v[j] - vref) / parts.rd * parts.r_th;
  // Capacitor nodes only: an op-amp output held by .ic would fight its
  // op-amp in the operating point.
  std::map<std::string, double> ic = {
      {b.hold_node, det.hold_v[shift]},
      {b.output_node, UniformPeriodicStart(det.hold_v, h, parts.tau_rc_s, shift)},
      {b.bias_ref_node, UniformPeriodicStart(ref_drive, h, parts.tau_ref_s, shift)},
      {b.coupling_node, vref + fe.coupling_offset_v}};
  spice::Waveform drive;
  drive.dt_s = h;
  drive.values.resize(std::size_t(m + per_cycle + 1));
  const double v0 = fe.nodes.at(b.drive_node).v0;
  for (std::size_t i = 0; i < drive.values.size(); ++i) drive.values[i] = drive_v[(i + shift) % std::size_t(m)] - v0;
  spice::TranSpec spec;
  spec.tstop_s = period + block;
  spec.tstep_s = o.fine_max_step_s;
  spec.tmax_s = o.coarse_max_step_s;
  spec.fine_windows = FineWindows(det, h, period, block, o);
  spec.fine_max_step_s = o.fine_max_step_s;
  spec.land_on_s = {period, block};
  Pass pass;
  for (int k = 0; k < o.max_passes; ++k) {
    pass = RunBackend(drive, spec, ic, fe.bias_input_v, o);
    ++r.passes;
    r.time_points += long(pass.tran.at("time").real.size());
    r.coupling_correction_v = pass.correction_v;
    r.error_estimate_v = 0.5 * std::fabs(pass.correction_v) + pass.residual_v;
    r.block_env_mean_v = pass.env_mean_v;
    r.reading_v = pass.env_mean_v - pass.correction_v;
    if (r.error_estimate_v <= o.settle_tol_v) {
      r.settled = true;
      break;
    }
    if (k + 1 < o.max_passes) ic = NextPassState(pass);
  }
  FinishBackend(pass, o, r);
}

// The next pass starts from this one's state at run time T (the phase the
// run starts at), with the copy's coupling capacitor at its periodic value.
std::map<std::string, double> SplitChain::NextPassState(const Pass& pass) {
  const SplitBench& b = options_.bench;
  const auto& t = pass.tran.at("time").real;
  std::map<std::string, double> ic = StateAt(pass.tran, pass.last_cycle_start);
  const auto& vin = pass.tran.at(V(b.coupling_input)).real;
  const auto& vnm = pass.tran.at(V(b.coupling_ref)).real;
  std::vector<double> drive_c(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) drive_c[i] = vin[i] - vnm[i];
  const double cap =
      FirstOrderPropagate(t, drive_c, Parts().tau_c_s, pass.cap_periodic_v, pass.block_start, pass.last_cycle_start);
  ic[b.coupling_node] = ic[b.coupling_input] - cap;
  return ic;
}

// The block's own figures from the last pass (cycle means and swings of the
// back-end nodes); the pass's vectors become last_tran.
void SplitChain::FinishBackend(Pass& pass, const SplitOptions& o, ReadingResult& r) {
  const SplitBench& b = options_.bench;
  const double period = 1.0 / o.freq_hz, block = o.block_cycles * period;
  const auto& t = pass.tran.at("time").real;
  const std::size_t i0 = pass.block_start;
  std::vector<double> tb(t.begin() + std::ptrdiff_t(i0), t.end());
  for (double& x : tb) x -= period;
  const auto& out = pass.tran.at(V(b.output_node)).real;
  r.cycle_means_v = CycleMeans(tb, std::vector<double>(out.begin() + std::ptrdiff_t(i0), out.end()), o.freq_hz);
  r.block_out_mean_v = spice::TimeAverage(t, out, period, period + block);
  for (const std::string& node : {b.drive_node, b.envelope_node, b.output_node}) {
    const auto& y = pass.tran.at(V(node)).real;
    const auto [mn, mx] = std::minmax_element(y.begin() + std::ptrdiff_t(i0), y.end());
    r.node_swing_v[node] = {*mn, *mx};
  }
  r.cycles_simulated = r.passes * (o.block_cycles + 1);
  r.runs = r.passes;
  r.last_tran = std::move(pass.tran);
}

}  // namespace seedsim::circuit
