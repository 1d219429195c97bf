#include "circuit/chain.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "circuit/data_dir.h"

namespace seedsim::circuit {

namespace {
spice::Engine::Options EngineOptions(const Chain::Options& o) {
  spice::Engine::Options e;
  e.external_step_rel_tol = o.external_step_rel_tol;
  e.external_filter_tau_s = o.external_filter_tau_s;
  return e;
}
}  // namespace

Chain::Chain() : Chain(Options{}) {}

Chain::Chain(Options options) : options_(std::move(options)), engine_(EngineOptions(options_)) { LoadBench(); }

void Chain::LoadBench() {
  std::vector<std::string> extra = options_.extra_netlist_lines;
  char buf[160];
  std::snprintf(buf, sizeof buf, ".options reltol=%.6g", options_.reltol);
  extra.insert(extra.begin(), buf);
  for (const auto& [node, v] : initial_conditions_) {
    std::snprintf(buf, sizeof buf, ".ic v(%s)=%.12g", node.c_str(), v);
    extra.push_back(buf);
  }
  if (options_.bench_lines.empty()) {
    engine_.LoadCircuitFile(DataPath(options_.bench_netlist), extra);
  } else {
    std::vector<std::string> lines = options_.bench_lines;  // vetted (spice/netlist_reader.h)
    lines.insert(lines.end(), extra.begin(), extra.end());
    engine_.LoadCircuit(lines);
  }
  ApplyParams();
}

// Order matters: `alterparam` is followed by `reset`, which undoes earlier
// `alter`s, so subcircuit parameters go first, then models, then instances.
void Chain::ApplyParams() {
  for (const auto& [name, value] : params_)
    if (name.rfind("param:", 0) == 0) engine_.AlterParam(name.substr(6), value);
  for (const auto& [name, value] : params_)
    if (name.rfind("model:", 0) == 0) {
      const std::string rest = name.substr(6);
      const auto colon = rest.find(':');
      if (colon == std::string::npos)
        throw spice::SpiceError(spice::ErrorKind::kUsage, "model override needs model:NAME:PARAM", name, {});
      engine_.AlterModel(rest.substr(0, colon), rest.substr(colon + 1), value);
    }
  for (const auto& [name, value] : params_)
    if (name.rfind("param:", 0) != 0 && name.rfind("model:", 0) != 0) engine_.Alter(name, value);
}

void Chain::SetAccuracy(const Accuracy& a) {
  const bool reload = a.reltol != options_.reltol;
  options_.reltol = a.reltol;
  options_.external_step_rel_tol = a.external_step_rel_tol;
  options_.max_step_s = a.max_step_s;
  engine_.SetExternalStepRelTol(a.external_step_rel_tol);
  if (reload) LoadBench();
}

void Chain::SetInitialConditions(const std::map<std::string, double>& node_v) {
  if (node_v == initial_conditions_) return;
  initial_conditions_ = node_v;
  LoadBench();
}

void Chain::SetParams(const std::map<std::string, double>& params) {
  const bool removed_any = std::any_of(params_.begin(), params_.end(),
                                       [&](const auto& kv) { return !params.count(kv.first); });
  params_ = params;
  if (removed_any) {
    LoadBench();  // parameters no longer overridden go back to the netlist values
  } else {
    ApplyParams();
  }
}

Chain::Result Chain::Run(const spice::Waveform& s1, const spice::Waveform& s2, double t_stop_s,
                         double average_s, const std::vector<std::string>& extra_vectors) {
  if (s1.end_s() + s1.dt_s < t_stop_s || s2.end_s() + s2.dt_s < t_stop_s)
    throw spice::SpiceError(spice::ErrorKind::kUsage, "sensor waveforms end before the transient does", "", {});
  if (!(average_s > 0.0) || average_s > t_stop_s)
    throw spice::SpiceError(spice::ErrorKind::kUsage, "averaging window must be in (0, t_stop]", "", {});
  engine_.SetExternalSource(options_.sensor1_source, s1);
  engine_.SetExternalSource(options_.sensor2_source, s2);
  std::vector<std::string> save = {options_.output_vector};
  save.insert(save.end(), extra_vectors.begin(), extra_vectors.end());
  if (std::find(extra_vectors.begin(), extra_vectors.end(), "all") != extra_vectors.end()) save.clear();
  spice::TranSpec spec;
  spec.tstop_s = t_stop_s;
  spec.tstep_s = std::min(1e-4, t_stop_s / 100.0);
  spec.tmax_s = options_.max_step_s;
  const auto start = std::chrono::steady_clock::now();
  Result r;
  r.tran = engine_.Tran(spec, save);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& t = r.tran.at("time").real;
  r.time_points = long(t.size());
  r.window_from_s = t_stop_s - average_s;
  r.window_to_s = t_stop_s;
  r.reading_v = spice::TimeAverage(t, r.tran.at(options_.output_vector).real, r.window_from_s, t_stop_s);
  return r;
}

}  // namespace seedsim::circuit
