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
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) {
      cells.push_back(cell);
      cell.clear();
    } else if (c != '\r') cell += c;
  }
  cells.push_back(cell);
  return cells;
}

// A CSV table with the file line of each row, for error messages.
struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // 1-based file line of each row

  const std::string& Cell(std::size_t r, std::size_t c) const {
    if (c >= rows[r].size())
      throw TableError(path, lines[r], header[c],
                       "missing value (the row has " + std::to_string(rows[r].size()) + " fields, the header " +
                           std::to_string(header.size()) + ")");
    return rows[r][c];
  }
  double Num(std::size_t r, std::size_t c) const {
    const std::string& v = Cell(r, c);
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(x))
      throw TableError(path, lines[r], header[c], "not a number: \"" + v + "\"");
    return x;
  }
  int Int(std::size_t r, std::size_t c, int lo, int hi) const {
    const double x = Num(r, c);
    if (x != std::floor(x) || x < lo || x > hi)
      throw TableError(path, lines[r], header[c],
                       "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got \"" +
                           Cell(r, c) + "\"");
    return int(x);
  }
};

// Parses a table's text whose first columns must be `expected` (in order).
CsvTable ParseCsv(const std::string& path, const std::string& text, const std::vector<std::string>& expected) {
  std::istringstream in(text);
  CsvTable t;
  t.path = path;
  std::string line;
  if (!std::getline(in, line)) throw TableError(path, 1, "", "empty file (expected a header line)");
  t.header = SplitCsvLine(line);
  for (std::size_t c = 0; c < expected.size(); ++c)
    if (c >= t.header.size() || t.header[c] != expected[c])
      throw TableError(path, 1, expected[c],
                       "header column " + std::to_string(c + 1) + " should be \"" + expected[c] + "\"" +
                           (c < t.header.size() ? ", found \"" + t.header[c] + "\"" : ", missing"));
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty() || line == "\r") continue;
    t.rows.push_back(SplitCsvLine(line));
    t.lines.push_back(n);
  }
  return t;
}

std::string ReadTableFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw TableError(path, 0, "", "not found or not a regular file");
  if (fs::file_size(path, ec) > (16u << 20)) throw TableError(path, 0, "", "larger than 16 MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TableError(path, 0, "", "cannot read the file");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
}  // namespace

TableError::TableError(const std::string& file, int line, const std::string& column, const std::string& message)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         (column.empty() ? "" : "column '" + column + "': ") + message),
      file_(file),
      line_(line),
      column_(column) {}

CommittedCalibration ParseCommittedCalibration(const std::string& calibration_csv, const std::string& global_csv,
                                               const std::string& calibration_name, const std::string& global_name) {
  CommittedCalibration c;
  const CsvTable cal = ParseCsv(calibration_name, calibration_csv,
                                {"seed_type", "freq_hz", "amp_mm", "model_degree", "c0_v", "c1_v_per_g_cm2",
                                 "c2_v_per_g2_cm4"});
  for (std::size_t r = 0; r < cal.rows.size(); ++r) {
    CommittedCalibration::Curve curve{cal.Int(r, 0, 1, 2), cal.Num(r, 1), cal.Num(r, 2), cal.Int(r, 3, 1, 2), {}};
    curve.coef = {cal.Num(r, 4), cal.Num(r, 5)};
    if (curve.degree == 2) curve.coef.push_back(cal.Num(r, 6));
    c.curves.push_back(curve);
  }
  std::map<int, GlobalModel> g;
  const std::map<std::string, int> basis = {{"1", 0}, {"u", 1}, {"v", 2}, {"u^2", 3}, {"u*v", 4}, {"v^2", 5}};
  const CsvTable glob =
      ParseCsv(global_name, global_csv, {"seed_type", "kappa_power", "basis", "coef_v", "residual_sd_v"});
  for (std::size_t r = 0; r < glob.rows.size(); ++r) {
    const int type = glob.Int(r, 0, 1, 2);
    const int power = glob.Int(r, 1, 0, 2);
    const auto b = basis.find(glob.Cell(r, 2));
    if (b == basis.end())
      throw TableError(glob.path, glob.lines[r], "basis",
                       "unknown basis \"" + glob.Cell(r, 2) + "\" (allowed: 1, u, v, u^2, u*v, v^2)");
    GlobalModel& m = g[type];
    m.coef.resize(18, 0.0);
    m.coef[std::size_t(power * 6 + b->second)] = glob.Num(r, 3);
    m.residual_sd = glob.Num(r, 4);
  }
  for (auto& [t, m] : g) c.global.emplace_back(t, m);
  if (c.curves.empty()) throw TableError(calibration_name, 0, "", "no calibration curves");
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
