#include "montecarlo/sample.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include <Eigen/Dense>

#include "calibration/fit.h"
#include "montecarlo/gum_repeatability.h"

namespace seedsim::montecarlo {

namespace {
// The factory calibration curve: least squares of degree min(2, n - 1)
// (through the points exactly for 2 or 3 loads).
calibration::PolyFit FactoryFit(const std::vector<double>& x, const std::vector<double>& y) {
  const int degree = std::min<int>(2, int(x.size()) - 1);
  Eigen::MatrixXd a(Eigen::Index(x.size()), degree + 1);
  Eigen::VectorXd b(Eigen::Index(x.size()));
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (int k = 0; k <= degree; ++k) a(Eigen::Index(i), k) = std::pow(x[i], k);
    b(Eigen::Index(i)) = y[i];
  }
  const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
  calibration::PolyFit f;
  f.degree = degree;
  f.n = int(x.size());
  for (int k = 0; k <= degree; ++k) f.coef.push_back(c(k));
  return f;
}
}  // namespace

std::vector<int> ValidationPointIndices(const MonteCarloPlan& plan) {
  std::vector<int> v;
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    if (!plan.points[i].factory_reference) v.push_back(int(i));
  return v;
}

Evaluator::Evaluator(const MonteCarloPlan& plan, Options options) : plan_(plan) {
  pipeline::Pipeline::Options o;
  o.out_dir = "";
  o.cache_dir = options.cache_dir;
  o.cache_circuit = false;  // every instrument is new: nothing to reuse, nothing worth keeping
  o.store_forces = true;
  // With a toleranced vibration input every reading has its own force: do not keep those.
  for (const auto& t : plan.tolerances)
    if (t.target.rfind("vibration.", 0) == 0) o.store_forces = false;
  pipe_ = std::make_unique<pipeline::Pipeline>(o);
  if (plan.HasMode("nominal")) {
    nominal_ = calibration::LoadCommittedCalibration(plan.tables_dir);
    have_nominal_ = true;
  }
}

Evaluator::~Evaluator() = default;

SampleRecord Evaluator::Evaluate(const std::vector<double>& values, std::uint64_t seed, std::uint64_t noise_index,
                                 const std::vector<int>& points_in) {
  const auto start = std::chrono::steady_clock::now();
  SampleRecord rec;
  rec.values = values;
  const std::size_t np = plan_.points.size();
  std::vector<int> points = points_in;
  if (points.empty())
    for (std::size_t i = 0; i < np; ++i) points.push_back(int(i));
  rec.readings_v.assign(np, NAN);
  // The truth per point: the bed's actual mass per area (whole seeds), as in
  // the calibration; the requested κ where a point was not read.
  std::vector<double> truth(np);
  for (std::size_t i = 0; i < np; ++i) truth[i] = plan_.points[i].kappa;
  for (int i : points) {
    const ValidationPoint& p = plan_.points[std::size_t(i)];
    const std::uint64_t force_seed = CounterHash(plan_.force_seed, std::uint64_t(i), NameId("force")) >> 1;
    const std::uint64_t noise_seed = CounterHash(seed, noise_index, NameId("noise") + std::uint64_t(i)) >> 1;
    scene::Scene s = InstrumentScene(plan_, values, p, force_seed, noise_seed);
    // GUM runs are finite differences: the split reading's back end at
    // reltol 1e-6, where its step-sequence jitter between readings of
    // slightly different parts is below 0.01 µV (0.5 µV at the default 1e-4;
    // tests/split_reading_test.cc).
    if (noise_index == kGumNoiseIndex && s.reading_method == "split") s.reltol = std::min(s.reltol, 1e-6);
    const pipeline::PointResult r = pipe_->Run(s).points.at(0);
    rec.readings_v[std::size_t(i)] = r.reading_v;
    if (r.sma_bed_g_cm2 > 0) truth[std::size_t(i)] = r.sma_bed_g_cm2;
    if (!r.settled) ++rec.unsettled;
  }
  const std::vector<int> vidx = ValidationPointIndices(plan_);
  rec.err_nominal_pct.assign(vidx.size(), NAN);
  rec.err_factory_pct.assign(vidx.size(), NAN);
  const double kmin = 0.2, kmax = 1.8;
  for (std::size_t v = 0; v < vidx.size(); ++v) {
    const ValidationPoint& p = plan_.points[std::size_t(vidx[v])];
    const double reading = rec.readings_v[std::size_t(vidx[v])];
    if (std::isnan(reading)) continue;
    if (have_nominal_) {
      const double k = nominal_.Estimate(p.seed_type, p.f_hz, p.amp_mm, reading, nullptr);
      const double kt = truth[std::size_t(vidx[v])];
      rec.err_nominal_pct[v] = (k - kt) / kt * 100.0;
    }
    if (plan_.HasMode("factory")) {
      std::vector<double> x, y;
      for (std::size_t i = 0; i < np; ++i)
        if (plan_.points[i].factory_reference && plan_.points[i].setting == p.setting && !std::isnan(rec.readings_v[i])) {
          x.push_back(truth[i]);
          y.push_back(rec.readings_v[i]);
        }
      if (x.size() >= 2) {
        const calibration::PolyFit fit = FactoryFit(x, y);
        const double k = fit.Invert(reading, kmin, kmax);
        const double kt = truth[std::size_t(vidx[v])];
        rec.err_factory_pct[v] = (k - kt) / kt * 100.0;
      }
    }
  }
  auto worst = [](const std::vector<double>& e) {
    double w = NAN;
    for (double x : e)
      if (!std::isnan(x)) w = std::isnan(w) ? std::fabs(x) : std::max(w, std::fabs(x));
    return w;
  };
  rec.worst_nominal_pct = worst(rec.err_nominal_pct);
  rec.worst_factory_pct = worst(rec.err_factory_pct);
  rec.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rec;
}

std::vector<int> GumPoints(const MonteCarloPlan& plan) {
  std::vector<int> pts = {plan.gum_point};
  const int setting = plan.points[std::size_t(plan.gum_point)].setting;
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    if (plan.points[i].factory_reference && plan.points[i].setting == setting) pts.push_back(int(i));
  return pts;
}

int GumTaskCount(const MonteCarloPlan& plan) {
  return plan.gum ? GumFirstRepeatTask(plan) + GumRepeatCount(plan) : 0;  // + the Type A repeats (gum_repeatability.h)
}

std::vector<double> GumTaskValues(const MonteCarloPlan& plan, int task) {
  std::vector<double> v;
  for (const auto& t : plan.tolerances) v.push_back(t.nominal);
  if (task > 0 && task < GumFirstRepeatTask(plan)) {  // repeats: the nominal instrument
    const std::size_t i = std::size_t((task - 1) / 2);
    const double u = plan.tolerances[i].StandardUncertaintySi(plan.lots);
    v[i] += (task % 2 == 1 ? -u : u);
  }
  return v;
}

}  // namespace seedsim::montecarlo
