// seedsim::montecarlo — tolerances in scenes and the Monte Carlo plan.
//
// A Monte Carlo scene is an ordinary scene (the nominal instrument) with a
// [montecarlo] table (validation points, factory calibration, spec, sampling)
// and one [[tolerance]] entry per varied input. Every key is documented in
// scenes/README.md ("Monte Carlo tolerances"); LoadMonteCarloPlan checks
// types, ranges and unknown keys and throws scene::SceneError naming the
// file, line and key.
//
// Model of a varied input x with nominal x0:
//   relative:  x = x0 · (1 + d_lot + d_instance)
//   absolute:  x = x0 + d_lot + d_instance
// d_instance is drawn per input from its own distribution; d_lot is drawn
// once per sample per lot name ([montecarlo.lots.NAME]) and shared by every
// input that names that lot (process variation common to a reel or a wafer).
// Inputs naming the same correlation group ([montecarlo.groups.NAME], rho)
// have their instance draws correlated through a Gaussian copula:
// z_i = √ρ·z_group + √(1−ρ)·z_own, each then mapped through its own
// distribution. Distributions: uniform on ±tol, normal with σ (default tol/3),
// normal truncated at ±tol (σ default tol/3).
//
// Thread-safety: plain values and pure functions.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <seedsim/montecarlo/counter_rng.h>
#include <seedsim/scene/scene.h>

namespace seedsim::montecarlo {

enum class Dist { kUniform, kNormal, kTruncNormal };

struct Deviation {
  Dist dist = Dist::kUniform;
  double tol = 0.0;    // half-width (uniform) or truncation bound (truncated normal); relative or SI
  double sigma = 0.0;  // normal / truncated normal σ before truncation
  // The deviation for a uniform u in (0, 1).
  double FromUniform(double u) const;
  // Standard deviation of the deviation (truncation included).
  double StandardUncertainty() const;
  // The largest |deviation| considered for worst-case corners: tol for
  // uniform and truncated normal, 3σ for an untruncated normal (capped).
  double Limit() const;
};

struct Tolerance {
  std::string target;     // see the list in scenes/README.md
  double nominal = 0.0;   // SI (from the scene unless given)
  bool relative = true;
  Deviation instance;
  std::string lot;        // empty: none
  std::string group;      // empty: none
  int line = 0;           // in the scene file, for messages
  // Standard uncertainty of x in SI units (instance and lot combined).
  double StandardUncertaintySi(const std::map<std::string, Deviation>& lots) const;
};

struct ValidationPoint {
  int seed_type;
  double f_hz, amp_mm, kappa;  // the setting as the instrument believes it, and the load
  bool factory_reference;      // a reference load of the factory calibration (mode b)
  int setting;                 // index of its (seed type, f, A) setting
};

// A design variant ([[variant]] in the scene; scenes/README.md, "Design
// variants"): the same instrument and tolerances on another bench netlist.
struct Variant {
  std::string name;           // letters, digits, '_' and '-' (its results' folder name)
  std::string bench_netlist;  // as circuit.bench_netlist
  std::string tables_dir;     // nominal calibration tables, resolved (default: the scene's)
  std::string tables_label;   // as written
  int line = 0;               // in the scene file, for messages
};

struct MonteCarloPlan {
  scene::Scene base;                       // the nominal instrument
  std::string scene_text_hash;             // of the scene file's bytes: a resumed run must use the same scene
  std::vector<Tolerance> tolerances;
  std::map<std::string, Deviation> lots;
  std::map<std::string, double> groups;    // name -> rho
  // [montecarlo]
  std::vector<int> seed_types = {1, 2};
  std::vector<double> freqs_hz = {9, 11, 13};   // validation settings, paired with amps_mm
  std::vector<double> amps_mm = {3, 4, 5};
  std::vector<double> kappas = {0.5, 1.1, 1.6}; // validation loads, g/cm²
  std::vector<double> factory_kappas = {0.2, 1.0, 1.8};
  std::vector<std::string> modes = {"nominal", "factory"};
  std::string tables_dir = "calibration";       // nominal calibration tables (mode "nominal"), resolved
  std::string tables_label = "calibration";     // as written in the scene
  double spec_pct = 3.5;
  Sampling sampling = Sampling::kLatinHypercube;
  int recycle_every = 25;                       // samples per worker process before it is replaced
  double sample_timeout_s = 900;                // a worker silent this long on one sample is killed
  bool gum = true;                              // sensitivity runs for the GUM budget
  int gum_point = -1;                           // validation point of the GUM budget (-1: middle)
  int corners = 5;                              // worst-case corners listed (cap)
  std::uint64_t force_seed = 20261215;          // force seeds of the validation points derive from it

  std::vector<ValidationPoint> points;          // readings of one sample (validation + references)
  std::vector<Variant> variants;                // [[variant]]: none, or two or more benches compared
  bool HasMode(const std::string& m) const;
};

MonteCarloPlan LoadMonteCarloPlan(const std::string& path);

// One built instrument: the value of every toleranced input (plan order).
std::vector<double> DrawSample(const MonteCarloPlan& plan, std::uint64_t seed, std::uint64_t index, std::uint64_t n);

// The scene of one reading of the instrument `values` at point p, with the
// force seed fixed per point and the noise seed drawn from (seed, index, p).
scene::Scene InstrumentScene(const MonteCarloPlan& plan, const std::vector<double>& values, const ValidationPoint& p,
                             std::uint64_t force_seed, std::uint64_t noise_seed);

// Targets other than circuit.params names (those are any other name).
const std::vector<std::string>& SpecialTargets();

// Empty when every drawn value of `values` (plan order) is physical, else
// "non-physical draw: TARGET = VALUE (why)": resistances, capacitances,
// inductances (circuit targets r*, c*, l*), tray mass, natural frequency,
// op-amp GBW, diode Is and the vibration at every point must be > 0, a
// damping ratio >= 0. Such a sample is recorded as failed with this reason.
std::string NonPhysicalDraw(const MonteCarloPlan& plan, const std::vector<double>& values);

// Throws scene::SceneError (scene file, the [[tolerance]]'s line, key
// tolerance.target) for a circuit target that is not one of `instances`
// (lower-case instance names of the loaded bench circuit).
void CheckCircuitTargets(const MonteCarloPlan& plan, const std::set<std::string>& instances);

// The plan of variant `v`: its bench and tables, no variants, and only the
// tolerances whose circuit target is one of `instances` (lower-case instance
// names of v's bench; special targets always stay). The targets left out
// are appended to `skipped` (may be null).
MonteCarloPlan VariantPlan(const MonteCarloPlan& plan, const Variant& v, const std::set<std::string>& instances,
                           std::vector<std::string>* skipped);

}  // namespace seedsim::montecarlo
