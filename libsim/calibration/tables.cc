// The committed calibration tables (calibration.csv, global.csv): a strict
// reader, kept apart from the calibration job so it can be fuzzed alone.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "calibration/calibrate.h"

namespace seedsim::calibration {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Committed calibration
// ---------------------------------------------------------------------------
namespace {
// Rows of a CSV text (header skipped), each with its 1-based line number.
std::vector<std::pair<int, std::vector<std::string>>> ParseCsv(const std::string& text) {
  std::vector<std::pair<int, std::vector<std::string>>> rows;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    if (++n == 1) continue;  // header
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      else if (c == ',' && !quoted) {
        cells.push_back(cell);
        cell.clear();
      } else cell += c;
    }
    cells.push_back(cell);
    rows.emplace_back(n, std::move(cells));
  }
  return rows;
}

std::string ReadTableFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw TableError(path + ": not found or not a regular file");
  if (fs::file_size(path, ec) > (16u << 20)) throw TableError(path + ": larger than 16 MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TableError(path + ": cannot read");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

struct CellReader {
  const std::string& file;
  int line;
  const std::vector<std::string>& cells;
  [[noreturn]] void Fail(std::size_t col, const std::string& why) const {
    throw TableError(file + ":" + std::to_string(line) + ": column " + std::to_string(col + 1) + ": " + why);
  }
  double Number(std::size_t col) const {
    if (col >= cells.size()) Fail(col, "missing");
    const std::string& c = cells[col];
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(c.c_str(), &end);
    if (c.empty() || end != c.c_str() + c.size() || !std::isfinite(v)) Fail(col, "not a finite number");
    return v;
  }
  int Integer(std::size_t col, int lo, int hi) const {
    const double v = Number(col);
    if (v != std::floor(v) || v < lo || v > hi)
      Fail(col, "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
    return int(v);
  }
};
}  // namespace

CommittedCalibration ParseCommittedCalibration(const std::string& calibration_csv, const std::string& global_csv,
                                               const std::string& calibration_name, const std::string& global_name) {
  CommittedCalibration c;
  for (const auto& [line, r] : ParseCsv(calibration_csv)) {
    const CellReader cr{calibration_name, line, r};
    if (r.size() < 7) cr.Fail(r.size(), "short row (" + std::to_string(r.size()) + " columns, at least 7 expected)");
    CommittedCalibration::Curve curve{cr.Integer(0, 1, 2), cr.Number(1), cr.Number(2), cr.Integer(3, 1, 2), {}};
    curve.coef = {cr.Number(4), cr.Number(5)};
    if (curve.degree == 2) curve.coef.push_back(cr.Number(6));
    c.curves.push_back(curve);
  }
  std::map<int, GlobalModel> g;
  const std::map<std::string, int> basis = {{"1", 0}, {"u", 1}, {"v", 2}, {"u^2", 3}, {"u*v", 4}, {"v^2", 5}};
  for (const auto& [line, r] : ParseCsv(global_csv)) {
    const CellReader cr{global_name, line, r};
    if (r.size() < 5) cr.Fail(r.size(), "short row (" + std::to_string(r.size()) + " columns, 5 expected)");
    const int type = cr.Integer(0, 1, 2);
    const int power = cr.Integer(1, 0, 2);
    const auto b = basis.find(r[2]);
    if (b == basis.end()) cr.Fail(2, "unknown basis term (expected 1, u, v, u^2, u*v or v^2)");
    GlobalModel& m = g[type];
    m.coef.resize(18, 0.0);
    m.coef[std::size_t(power * 6 + b->second)] = cr.Number(3);
    m.residual_sd = cr.Number(4);
  }
  for (auto& [t, m] : g) c.global.emplace_back(t, m);
  if (c.curves.empty()) throw TableError(calibration_name + " has no curves");
  double fmin = 1e9, fmax = -1e9, amin = 1e9, amax = -1e9;
  for (const auto& cv : c.curves) {
    fmin = std::min(fmin, cv.f_hz);
    fmax = std::max(fmax, cv.f_hz);
    amin = std::min(amin, cv.amp_mm);
    amax = std::max(amax, cv.amp_mm);
  }
  c.f_min = fmin, c.f_max = fmax, c.a_min = amin, c.a_max = amax;
  return c;
}

CommittedCalibration LoadCommittedCalibration(const std::string& dir) {
  const std::string cal = dir + "/calibration.csv", glob = dir + "/global.csv";
  return ParseCommittedCalibration(ReadTableFile(cal), ReadTableFile(glob), cal, glob);
}

double CommittedCalibration::Estimate(int seed_type, double f, double a, double reading, std::string* used) const {
  for (const Curve& cv : curves)
    if (cv.seed_type == seed_type && std::fabs(cv.f_hz - f) < 1e-9 && std::fabs(cv.amp_mm - a) < 1e-9) {
      PolyFit p;
      p.degree = cv.degree;
      p.coef = cv.coef;
      if (used) *used = "setting";
      return p.Invert(reading, kappa_min, kappa_max);
    }
  for (const auto& [t, m] : global)
    if (t == seed_type) {
      if (used) *used = "global";
      return m.Invert(reading, f, a, kappa_min, kappa_max);
    }
  throw std::runtime_error("no calibration for seed type " + std::to_string(seed_type));
}

}  // namespace seedsim::calibration
