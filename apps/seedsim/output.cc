#include "seedsim/output.h"

#include <algorithm>
#include <atomic>
#include <memory>

#include "pipeline/cache_limit.h"
#include "pipeline/pipeline.h"
#include "seedsim/exit_codes.h"
#include "seedsim/version.h"
#include "spice/ngspice_version.h"

namespace seedsim::app {

namespace {
std::atomic<bool> g_quiet{false};
}

void SetQuiet(bool quiet) { g_quiet = quiet; }
bool Quiet() { return g_quiet; }

progress::Callback CliProgress() {
  if (Quiet()) return {};
  static const std::shared_ptr<progress::TextRenderer> renderer = std::make_shared<progress::TextRenderer>();
  return progress::TextRenderer::AsCallback(renderer);
}

std::string CacheArgs::Dir() const {
  if (no_cache) return "";
  if (const std::string why = pipeline::OutputParentProblem(dir); !why.empty()) throw OutputError("--cache-dir: " + why);
  return dir;
}

void AddCacheOptions(CLI::App* cmd, CacheArgs& a, bool with_no_cache, const char* default_dir) {
  a.dir = default_dir ? std::string() : pipeline::DefaultCacheDir();
  CLI::Option* dir = cmd->add_option(
      "--cache-dir,--cache", a.dir,
      std::string("cache folder for force waveforms and circuit results (default ") +
          (default_dir ? default_dir : "$SEEDSIM_CACHE_DIR or .seedsim-cache") + ")");
  if (!default_dir) dir->capture_default_str();
  cmd->add_option("--cache-max-mb", a.max_mb,
                  "size cap of the cache folder, MB; least recently used entries are evicted (default 4096, and "
                  "the scene's cache.max_mb for the entries its run wrote; 0 = no cap)")
      ->check(CLI::Range(0.0, 1e7));
  if (with_no_cache) cmd->add_flag("--no-cache", a.no_cache, "neither read nor write any cache (nothing left on disk)");
}

std::string Plural(std::size_t n, const std::string& one, const std::string& many) {
  return std::to_string(n) + " " + (n == 1 ? one : many.empty() ? one + "s" : many);
}

const CLI::App& SelectedCommand(const CLI::App& app) {
  const CLI::App* cur = &app;
  for (;;) {
    const std::vector<CLI::App*> sub = cur->get_subcommands();
    if (sub.empty()) return *cur;
    cur = sub.front();
  }
}

std::string CommandPath(const CLI::App& app) {
  std::string path = "seedsim";
  const CLI::App* cur = &app;
  for (;;) {
    const std::vector<CLI::App*> sub = cur->get_subcommands();
    if (sub.empty()) return path;
    cur = sub.front();
    path += " " + cur->get_name();
  }
}

void PrintError(const std::string& command, const std::string& message, bool hint) {
  std::string line = command + ": error: " + message;
  if (hint) line += " (see '" + command + " --help')";
  std::fprintf(stderr, "%s\n", line.c_str());
}

std::size_t EditDistance(const std::string& a, const std::string& b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::vector<std::string> DidYouMean(const std::string& typed, const std::vector<std::string>& candidates) {
  // Compared without leading dashes: "--jsn" against "--json" is "jsn" against "json".
  auto bare = [](const std::string& s) { return s.substr(std::min(s.find_first_not_of('-'), s.size())); };
  const std::string t = bare(typed);
  std::vector<std::string> best;
  std::size_t best_d = 3;
  for (const std::string& c : candidates) {
    const std::string b = bare(c);
    std::size_t d = EditDistance(t, b);
    const bool prefix = t.size() >= 2 && b.size() > t.size() && b.compare(0, t.size(), t) == 0;
    if (d > 2 || d >= b.size()) {
      if (!prefix) continue;
      d = 2;  // a prefix ranks with the farthest near miss
    }
    if (d < best_d) {
      best_d = d;
      best.clear();
    }
    if (d == best_d && std::find(best.begin(), best.end(), c) == best.end()) best.push_back(c);
  }
  return best;
}

std::string DidYouMeanText(const std::vector<std::string>& s) {
  if (s.empty()) return "";
  std::string t = "; did you mean '" + s[0] + "'";
  for (std::size_t i = 1; i < s.size(); ++i) t += (i + 1 == s.size() ? " or '" : ", '") + s[i] + "'";
  return t + "?";
}

namespace {

std::vector<std::string> CommandNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(sub->get_name());
  return names;
}

// The option names a command accepts: its own and (fallthrough) its parents'.
std::vector<std::string> OptionNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* cur = &app; cur; cur = cur->get_parent())
    for (const CLI::Option* o : cur->get_options()) {
      for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
      for (const std::string& s : o->get_snames()) names.push_back("-" + s);
    }
  return names;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

}  // namespace

std::string ParseErrorMessage(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App& cmd = SelectedCommand(app);
  const std::vector<std::string> extra = app.remaining(true);
  if (!extra.empty()) {
    const std::string& x = extra.front();
    if (x.size() > 1 && x[0] == '-') {
      const std::string name = x.substr(0, x.find('='));
      return "unknown option '" + name + "'" + DidYouMeanText(DidYouMean(name, OptionNames(cmd)));
    }
    const std::vector<std::string> commands = CommandNames(cmd);
    if (!commands.empty()) return "unknown command '" + x + "'" + DidYouMeanText(DidYouMean(x, commands));
    return "unexpected argument '" + x + "'";
  }
  if (dynamic_cast<const CLI::RequiredError*>(&e) && cmd.get_subcommands().empty() && !CommandNames(cmd).empty() &&
      cmd.get_require_subcommand_min() > 0)
    return "a command is required: " + Join(CommandNames(cmd));
  return e.what();
}

void AddVersionKeys(nlohmann::json& j) {
  j["seedsim_version"] = kVersion;
  j["git_commit"] = GitCommit();
  j["ngspice_version"] = spice::NgspiceVersion();
}
void AddVersionKeys(nlohmann::ordered_json& j) {
  j["seedsim_version"] = kVersion;
  j["git_commit"] = GitCommit();
  j["ngspice_version"] = spice::NgspiceVersion();
}

}  // namespace seedsim::app
