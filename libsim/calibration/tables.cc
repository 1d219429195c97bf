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

}  // namespace

std::string ReadTableFile(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw TableError(path, 0, "", "not found or not a regular file");
  if (fs::file_size(path, ec) > (16u << 20)) throw TableError(path, 0, "", "larger than 16 MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TableError(path, 0, "", "cannot read the file");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TableError::TableError(const std::string& file, int line, const std::string& column, const std::string& message)
    : std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
                         (column.empty() ? "" : "column '" + column + "': ") + message),
      file_(file),
      line_(line),
      column_(column) {}

CommittedCalibration ParseCommittedCalibration(const std::string& calibration_csv, const std::string& global_csv,
                                               const std::string& calibration_name, const std::string& global_name,
                                               const std::string& interpolation_csv,
                                               const std::string& interpolation_name) {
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
  if (!interpolation_csv.empty()) {
    const CsvTable t = ParseCsv(interpolation_name, interpolation_csv,
                                {"seed_type", "kappa_node_g_cm2", "kernel_nu", "warp_delta", "len_x", "len_freq_hz",
                                 "sd_scale"});
    std::map<int, std::vector<std::size_t>> rows;
    for (std::size_t r = 0; r < t.rows.size(); ++r) rows[t.Int(r, 0, 1, 2)].push_back(r);
    for (const auto& [type, rs] : rows) {
      const std::size_t last = rs.back();
      if (rs.size() != 3)
        throw TableError(t.path, t.lines[last], "seed_type",
                         "seed type " + std::to_string(type) + " has " + std::to_string(rs.size()) +
                             " rows; expected 3 (one per kappa node)");
      CurveInterpolator ip;
      auto positive = [&](std::size_t r, std::size_t col) {
        const double v = t.Num(r, col);
        if (!(v > 0)) throw TableError(t.path, t.lines[r], t.header[col], "must be > 0, got \"" + t.Cell(r, col) + "\"");
        return v;
      };
      ip.nu = t.Num(rs[0], 2);
      ip.warp_delta = positive(rs[0], 3);
      ip.len_x = positive(rs[0], 4);
      ip.len_freq_hz = positive(rs[0], 5);
      ip.sd_scale = positive(rs[0], 6);
      if (ip.nu != 0.5 && ip.nu != 1.5 && ip.nu != 2.5)
        throw TableError(t.path, t.lines[rs[0]], "kernel_nu", "must be 0.5, 1.5 or 2.5, got \"" + t.Cell(rs[0], 2) + "\"");
      for (std::size_t j = 0; j < 3; ++j) {
        const std::size_t r = rs[j];
        ip.kappa_nodes[j] = positive(r, 1);
        if (j > 0 && !(ip.kappa_nodes[j] > ip.kappa_nodes[j - 1]))
          throw TableError(t.path, t.lines[r], "kappa_node_g_cm2", "kappa nodes must increase within a seed type");
        for (std::size_t col = 2; col <= 6; ++col)
          if (t.Num(r, col) != t.Num(rs[0], col))
            throw TableError(t.path, t.lines[r], t.header[col], "differs from the seed type's first row");
      }
      for (const CommittedCalibration::Curve& cv : c.curves)
        if (cv.seed_type == type)
          ip.nodes.push_back({cv.f_hz, cv.amp_mm, {cv.coef[0], cv.coef[1], cv.degree == 2 ? cv.coef[2] : 0.0}});
      try {
        ip.Prepare();
      } catch (const std::invalid_argument& e) {
        throw TableError(t.path, t.lines[rs[0]], "seed_type",
                         std::string("cannot interpolate the curves of ") + calibration_name + ": " + e.what());
      }
      c.interp.emplace_back(type, std::move(ip));
    }
  }
  return c;
}

CommittedCalibration LoadCommittedCalibration(const std::string& dir) {
  const std::string cal = dir + "/calibration.csv", glob = dir + "/global.csv", interp = dir + "/interpolation.csv";
  std::error_code ec;
  const bool have_interp = fs::exists(interp, ec);
  std::string interp_text = have_interp ? ReadTableFile(interp) : std::string();
  if (have_interp && interp_text.empty()) throw TableError(interp, 1, "", "empty file (expected a header line)");
  return ParseCommittedCalibration(ReadTableFile(cal), ReadTableFile(glob), cal, glob, interp_text, interp);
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
  for (const auto& [t, ip] : interp)
    if (t == seed_type) {
      if (used) *used = "interp";
      return ip.Invert(reading, f, a, kappa_min, kappa_max);
    }
  for (const auto& [t, m] : global)
    if (t == seed_type) {
      if (used) *used = "global";
      return m.Invert(reading, f, a, kappa_min, kappa_max);
    }
  throw std::runtime_error("no calibration for seed type " + std::to_string(seed_type));
}

std::vector<Reading> ParseReadingsCsv(const std::string& text, const std::string& name) {
  const CsvTable t = ParseCsv(name, text,
                              {"seed_type", "freq_hz", "amp_mm", "sma_g_cm2", "repeat", "offgrid", "force_seed",
                               "noise_seed", "reading_v", "settled", "adversarial", "sma_bed_g_cm2"});
  std::vector<Reading> out;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    Reading x{};
    x.seed_type = t.Int(r, 0, 1, 2);
    x.f_hz = t.Num(r, 1);
    x.amp_mm = t.Num(r, 2);
    x.kappa = t.Num(r, 3);
    x.repeat = t.Int(r, 4, 0, 1 << 20);
    x.offgrid = t.Int(r, 5, 0, 1) == 1;
    x.reading_v = t.Num(r, 8);
    x.settled = t.Int(r, 9, 0, 1) == 1;
    x.adversarial = t.Int(r, 10, 0, 1) == 1;
    x.kappa_bed = t.Num(r, 11);
    if (!(x.f_hz > 0) || !(x.amp_mm > 0) || !(x.kappa > 0) || !(x.kappa_bed > 0))
      throw TableError(t.path, t.lines[r], "freq_hz", "frequency, amplitude and both kappas must be > 0");
    if (t.header.size() > 12 && t.header[12] == "reading_path") x.reading_path = t.Cell(r, 12);
    out.push_back(x);
  }
  return out;
}

std::vector<SettingAveraging> ParseAveragingCsv(const std::string& text, const std::string& name) {
  const CsvTable t = ParseCsv(name, text,
                              {"seed_type", "freq_hz", "amp_mm", "gamma", "sma_g_cm2", "pilot_records", "pilot_cycles",
                               "cycle_scatter_rel", "lag1_correlation", "fixed_average_cycles", "fixed_scatter_rel",
                               "scatter_budget_rel", "cycles_for_budget", "average_s_for_budget",
                               "min_cycles_for_budget"});
  std::vector<SettingAveraging> out;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    SettingAveraging a;
    a.seed_type = t.Int(r, 0, 1, 2);
    a.f_hz = t.Num(r, 1);
    a.amp_mm = t.Num(r, 2);
    a.gamma = t.Num(r, 3);
    a.kappa_g_cm2 = t.Num(r, 4);
    a.pilot_records = t.Int(r, 5, 0, 1 << 20);
    a.pilot_cycles = t.Int(r, 6, 0, 1 << 20);
    a.cycle_scatter_rel = t.Num(r, 7);
    if (a.cycle_scatter_rel < 0) throw TableError(t.path, t.lines[r], "cycle_scatter_rel", "must be >= 0");
    a.lag1_correlation = t.Num(r, 8);
    if (a.lag1_correlation < -1 || a.lag1_correlation > 1)
      throw TableError(t.path, t.lines[r], "lag1_correlation", "must be in [-1, 1]");
    a.fixed_scatter_rel = t.Num(r, 10);
    a.cycles_for_budget = t.Int(r, 12, 0, 1 << 20);
    a.seconds_for_budget = t.Num(r, 13);
    a.min_cycles_for_budget = t.Int(r, 14, 0, 1 << 20);
    out.push_back(a);
  }
  return out;
}

}  // namespace seedsim::calibration
