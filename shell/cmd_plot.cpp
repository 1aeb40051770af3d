// `taskphase plot DB`: learning curves from the results store, mean ± 1σ across seeds, via gnuplot.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "shell/commands.h"
#include "store/sqlite.h"

namespace tp::shell {
namespace {

struct Point {
  double x, y;
};

struct RunCurve {
  int64_t id;
  std::string domain, algorithm, name;
  std::string group;  // the legend's label: the --group-by value
  std::vector<Point> metric, beta;
  double demo_level = NAN;
};

struct PlotArgs {
  std::string db, out = "curve.png", metric = "eval_score", x = "env_steps", title;
  std::string beta_key = "beta", demo_key = "demo_level";
  bool demo_key_given = false;
  // algorithm | experiment | name | a stored config key (e.g. ppo.guide_coef)
  std::string group_by = "algorithm";
  std::vector<int64_t> runs;
  int points = 100;
};

std::vector<Point> series(store::Database& db, int64_t run, const std::string& key,
                          const std::string& x) {
  auto st = db.prepare("SELECT " + x +
                       ", value FROM metrics WHERE run = ? AND key = ? AND value IS NOT NULL AND " +
                       x + " IS NOT NULL ORDER BY iter");
  st.bind(1, run).bind(2, key);
  std::vector<Point> out;
  while (st.step()) out.push_back({st.real(0), st.real(1)});
  return out;
}

// Mean and sample standard deviation (0 for one value) from the sum and the sum of squares.
struct MeanSd {
  double mean, sd;
};
MeanSd mean_sd(double s, double s2, double n) {
  const double mean = s / n;
  return {mean, n > 1 ? std::sqrt(std::max(0.0, (s2 - n * mean * mean) / (n - 1))) : 0.0};
}

// Value of a piecewise-linear curve at x (held constant outside its range).
double at(const std::vector<Point>& c, double x) {
  if (x <= c.front().x) return c.front().y;
  if (x >= c.back().x) return c.back().y;
  auto it =
      std::lower_bound(c.begin(), c.end(), x, [](const Point& p, double v) { return p.x < v; });
  const Point& b = *it;
  const Point& a = *(it - 1);
  if (b.x == a.x) return b.y;
  return a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
}

bool parse(int argc, char** argv, PlotArgs& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto need = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase plot: %s needs a value\n", k.c_str());
        return nullptr;
      }
      return argv[++i];
    };
    const char* v = nullptr;
    if (k == "-o" || k == "--output") {
      if (!(v = need())) return false;
      a.out = v;
    } else if (k == "--metric") {
      if (!(v = need())) return false;
      a.metric = v;
    } else if (k == "--x") {
      if (!(v = need())) return false;
      a.x = v;
      if (a.x != "env_steps" && a.x != "wall_s" && a.x != "iter") {
        std::fprintf(stderr, "taskphase plot: --x must be env_steps | wall_s | iter\n");
        return false;
      }
    } else if (k == "--runs") {
      if (!(v = need())) return false;
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const long long id = std::strtoll(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || id < 1) {
          std::fprintf(stderr, "taskphase plot: --runs takes run ids like 1,2,5 (bad '%s')\n",
                       item.c_str());
          return false;
        }
        a.runs.push_back(id);
      }
    } else if (k == "--title") {
      if (!(v = need())) return false;
      a.title = v;
    } else if (k == "--beta-key") {
      if (!(v = need())) return false;
      a.beta_key = v;
    } else if (k == "--demo-key") {
      if (!(v = need())) return false;
      a.demo_key = v;
      a.demo_key_given = true;
    } else if (k == "--group-by") {
      if (!(v = need())) return false;
      a.group_by = v;
      if (a.group_by.empty() || a.group_by.find_first_of("\"'") != std::string::npos) {
        std::fprintf(stderr,
                     "taskphase plot: --group-by takes algorithm | experiment | name | a config "
                     "key such as ppo.guide_coef\n");
        return false;
      }
    } else if (!k.empty() && k[0] == '-') {
      std::fprintf(stderr, "taskphase plot: unknown option '%s' (see --help)\n", k.c_str());
      return false;
    } else if (a.db.empty()) {
      a.db = k;
    } else {
      std::fprintf(stderr, "taskphase plot: unexpected argument '%s'\n", k.c_str());
      return false;
    }
  }
  if (a.db.empty()) {
    std::fprintf(stderr, "taskphase plot: missing DB (see --help)\n");
    return false;
  }
  return true;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("''") : std::string(1, c);
  return out + "'";
}

// At most about six x tick labels on a 560-pixel panel: a 1/2/5 step, labelled with SI prefixes
// and a decimal only where the step needs one (gnuplot's own choice ran "20.0M" labels into each
// other at 100M steps).
std::string x_tics(double xmax) {
  if (!(xmax > 0)) return "set xtics autofreq\nset format x '%.1s%c'\n";
  const double raw = xmax / 5.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  // The SI unit the labels use is 1000^k <= the largest tick; whole multiples need no decimal.
  const double unit = std::pow(1000.0, std::floor(std::log10(std::max(xmax, 1.0)) / 3.0));
  const double ratio = step / unit;
  const bool whole = std::fabs(ratio - std::round(ratio)) < 1e-9 && ratio >= 1.0;
  std::ostringstream os;
  os.precision(17);
  os << "set xtics 0," << step << "\nset format x '" << (whole ? "%.0s%c" : "%.1s%c") << "'\n";
  return os.str();
}

// A request the database cannot answer (missing runs, no run with the metric): exit status 2.
struct PlotRequestError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The demonstrator's level is a score: drawn beside score metrics (eval_score, train_score_300,
// sealed_score, ...) or when --demo-key names it, never beside entropy or a loss, whose axis it
// would mislabel; --demo-key none hides it.
bool draws_demo_level(const PlotArgs& a) {
  if (a.demo_key == "none") return false;
  return a.demo_key_given || a.metric.find("score") != std::string::npos;
}

// The runs asked for, each with its group, metric, beta and demonstrator level.
std::vector<RunCurve> read_runs(store::Database& db, const PlotArgs& a) {
  // The group of a run: a column, its experiment's name, or a config key as stored (flat keys
  // such as "ppo.guide_coef", quoted so that the dot is part of the name).
  const bool by_key =
      a.group_by != "algorithm" && a.group_by != "name" && a.group_by != "experiment";
  std::string group_sql = "runs." + a.group_by;
  if (a.group_by == "experiment") {
    group_sql = "(SELECT e.name FROM experiments e WHERE e.id = runs.experiment)";
  } else if (by_key) {
    group_sql = "json_extract(runs.config, '$.\"" + a.group_by + "\"')";
  }
  std::string sql = "SELECT id, domain, algorithm, name, " + group_sql + " FROM runs";
  if (!a.runs.empty()) {
    sql += " WHERE id IN (";
    for (size_t k = 0; k < a.runs.size(); ++k) sql += (k ? ",?" : "?");
    sql += ")";
  }
  sql += " ORDER BY domain, algorithm, id";
  auto st = db.prepare(sql);
  for (size_t k = 0; k < a.runs.size(); ++k) st.bind(static_cast<int>(k + 1), a.runs[k]);
  std::vector<RunCurve> runs;
  while (st.step()) {
    std::string group = st.is_null(4) ? std::string("(unset)") : st.text(4);
    if (by_key) group = a.group_by + "=" + group;
    runs.push_back({st.integer(0), st.text(1), st.text(2), st.text(3), group, {}, {}, NAN});
  }
  if (!a.runs.empty() && runs.size() != a.runs.size())
    throw PlotRequestError("some of the requested runs do not exist in " + a.db);
  for (auto& r : runs) {
    r.metric = series(db, r.id, a.metric, a.x);
    r.beta = series(db, r.id, a.beta_key, a.x);
    if (!draws_demo_level(a)) continue;
    auto d = series(db, r.id, a.demo_key, a.x);
    if (!d.empty()) r.demo_level = d.back().y;
  }
  return runs;
}

// domain -> group -> its runs (those with the metric).
using Groups = std::map<std::string, std::map<std::string, std::vector<const RunCurve*>>>;

// The demonstrator's level drawn in one domain's panel: the mean over its runs that have one, NaN
// when none has.
double panel_demo_level(const Groups::mapped_type& groups_of_domain) {
  double sum = 0.0;
  int n = 0;
  for (const auto& [group, members] : groups_of_domain)
    for (const RunCurve* r : members)
      if (std::isfinite(r->demo_level)) sum += r->demo_level, ++n;
  return n > 0 ? sum / n : NAN;
}

// One group's data file and its plot clauses: a metric logged once per run (a closing or sealed
// evaluation, perhaps at each run's own iteration) has no common range to draw a curve over, so
// its mean ± 1σ is one point at the runs' mean x, with error bars; otherwise the mean ± 1σ band
// over the runs' common range and, when every run logs it, the mean beta on the right axis.
// Returns whether a beta line was drawn.
bool plot_group(const std::string& group, const std::vector<const RunCurve*>& members, int color,
                const std::string& file, int points, std::ostringstream& plots) {
  double xmax = INFINITY;
  for (const RunCurve* r : members) xmax = std::min(xmax, r->metric.back().x);
  double xmin = 0.0;
  for (const RunCurve* r : members) xmin = std::max(xmin, r->metric.front().x);
  std::ofstream f(file);
  const int P = std::max(2, points);
  bool single = true;
  for (const RunCurve* r : members) single = single && r->metric.size() == 1;
  bool has_beta = !single;
  for (const RunCurve* r : members) has_beta = has_beta && !r->beta.empty();
  const std::string label = group + " (" + std::to_string(members.size()) + " seed" +
                            (members.size() > 1 ? "s" : "") + ")";
  if (single) {
    double sx = 0, s = 0, s2 = 0;
    for (const RunCurve* r : members) {
      sx += r->metric[0].x;
      s += r->metric[0].y;
      s2 += r->metric[0].y * r->metric[0].y;
    }
    const double n = static_cast<double>(members.size());
    const auto [mean, sd] = mean_sd(s, s2, n);
    f << sx / n << ' ' << mean << ' ' << mean - sd << ' ' << mean + sd << '\n';
    plots << (plots.tellp() > 0 ? ", " : "") << quote(file)
          << " using 1:2:3:4 with yerrorbars pt 7 ps 1.5 lw 2 lc " << color << " title "
          << quote(label);
    return false;
  }
  for (int p = 0; p < P; ++p) {
    const double x = members.size() == 1 && p == 0 ? xmin : xmin + (xmax - xmin) * p / (P - 1);
    double s = 0, s2 = 0, b = 0;
    for (const RunCurve* r : members) {
      const double y = at(r->metric, x);
      s += y;
      s2 += y * y;
      if (has_beta) b += at(r->beta, x);
    }
    const double n = static_cast<double>(members.size());
    const auto [mean, sd] = mean_sd(s, s2, n);
    f << x << ' ' << mean << ' ' << mean - sd << ' ' << mean + sd << ' ' << (has_beta ? b / n : NAN)
      << '\n';
  }
  plots << (plots.tellp() > 0 ? ", " : "") << quote(file) << " using 1:3:4 with filledcurves lc "
        << color << " notitle, " << quote(file) << " using 1:2 with lines lw 2 lc " << color
        << " title " << quote(label);
  if (has_beta) {
    plots << ", " << quote(file) << " using 1:5 axes x1y2 with lines dt 2 lw 1 lc " << color
          << " title " << quote("β " + group);
  }
  return has_beta;
}

// The gnuplot script: one panel per domain, one colour per group across every panel, data files
// written into `dir`.
std::string plot_script(const Groups& groups, const PlotArgs& a, const std::string& dir) {
  std::ostringstream gp;
  const int panels = static_cast<int>(groups.size());
  gp << "set terminal pngcairo size " << 560 * panels << ",500 font ',10'\n";
  gp << "set output " << quote(a.out) << "\n";
  gp << "set multiplot layout 1," << panels;
  if (!a.title.empty()) gp << " title " << quote(a.title);
  // Metric names contain underscores: no enhanced-text subscripts. SI prefixes keep step
  // counts readable (2.5M rather than 2.5x10^6).
  gp << "\nset termoption noenhanced\nset key below font ',9'\nset grid\n"
     << "set style fill transparent solid 0.2 noborder\n";
  std::map<std::string, int> colour_of;
  for (const auto& [domain, algs] : groups)
    for (const auto& [alg, members] : algs) colour_of.emplace(alg, 0);
  int next_colour = 1;
  for (auto& [alg, c] : colour_of) c = next_colour++;
  int file_no = 0;
  for (const auto& [domain, algs] : groups) {
    double panel_xmax = 0.0;
    for (const auto& [alg, members] : algs)
      for (const RunCurve* r : members) panel_xmax = std::max(panel_xmax, r->metric.back().x);
    gp << x_tics(panel_xmax);
    std::ostringstream plots;
    bool any_beta = false;
    for (const auto& [alg, members] : algs) {
      const std::string file = dir + "/s" + std::to_string(file_no++) + ".dat";
      any_beta |= plot_group(alg, members, colour_of[alg], file, a.points, plots);
    }
    const double demo = panel_demo_level(algs);
    if (std::isfinite(demo))
      plots << ", " << demo << " with lines dt 3 lw 2 lc rgb 'black' title 'demonstrator'";
    gp << "set title " << quote(domain) << "\n";
    gp << "set xlabel "
       << quote(a.x == "env_steps" ? "environment steps"
                : a.x == "wall_s"  ? "wall time (s)"
                                   : "iteration")
       << "\n";
    gp << "set ylabel " << quote(a.metric) << "\n";
    if (any_beta) {
      gp << "set y2label 'β (agent share / phase)'\nset y2range [0:1.05]\nset y2tics 0.2\nset "
            "ytics nomirror\n";
    } else {
      gp << "unset y2label\nunset y2tics\nset ytics mirror\n";
    }
    gp << "plot " << plots.str() << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

// Runs gnuplot on the script; on failure prints its output and keeps the script. Returns whether
// it succeeded.
bool run_gnuplot(const std::string& script) {
  const std::string cmd = "gnuplot " + quote(script) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot start gnuplot (apt-get install gnuplot-nox)");
  std::string output;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) output += buf;
  if (pclose(p) != 0) {
    std::fprintf(stderr, "taskphase plot: gnuplot failed (script kept in %s):\n%s", script.c_str(),
                 output.c_str());
    return false;
  }
  return true;
}

void print_summary(const Groups& groups, const PlotArgs& a, size_t runs) {
  const int panels = static_cast<int>(groups.size());
  std::printf("wrote %s (%zu runs, %d domain panel%s, metric %s)\n", a.out.c_str(), runs, panels,
              panels > 1 ? "s" : "", a.metric.c_str());
  for (const auto& [domain, members_of] : groups) {
    std::printf("  %s:", domain.c_str());
    const char* sep = " ";
    for (const auto& [group, members] : members_of) {
      std::printf("%s%s (%zu run%s)", sep, group.c_str(), members.size(),
                  members.size() > 1 ? "s" : "");
      sep = ", ";
    }
    const double demo = panel_demo_level(members_of);
    if (std::isfinite(demo)) std::printf("; demonstrator %.3f", demo);
    std::printf("\n");
  }
}

int plot_main(int argc, char** argv) {
  PlotArgs a;
  if (!parse(argc, argv, a)) return 2;
  struct stat sb;
  if (stat(a.db.c_str(), &sb) != 0) {
    std::fprintf(stderr, "taskphase plot: %s: no such database\n", a.db.c_str());
    return 2;
  }
  try {
    store::Database db(a.db, /*readonly=*/true);
    const std::vector<RunCurve> runs = read_runs(db, a);
    Groups groups;
    for (const auto& r : runs)
      if (!r.metric.empty()) groups[r.domain][r.group].push_back(&r);
    if (groups.empty())
      throw PlotRequestError("no run in " + a.db + " has metric '" + a.metric + "'");
    char dir_template[] = "/tmp/taskphase-plot-XXXXXX";
    const char* dir = mkdtemp(dir_template);
    if (!dir) throw std::runtime_error("cannot create a temporary directory");
    const std::string script = std::string(dir) + "/plot.gp";
    std::ofstream(script) << plot_script(groups, a, dir);
    if (!run_gnuplot(script)) return 1;
    print_summary(groups, a, runs.size());
    return 0;
  } catch (const PlotRequestError& e) {
    std::fprintf(stderr, "taskphase plot: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase plot: %s\n", e.what());
    return 1;
  }
}

}  // namespace

extern const Command command_plot{
    "plot",
    "DB [--runs ID,...] [--metric KEY] [--group-by G] [--x env_steps|wall_s|iter] [-o OUT.png]",
    "learning curves from a results database (gnuplot PNG)",
    "Draws one panel per domain. Runs are grouped by algorithm (or --group-by); each group is\n"
    "drawn as the mean across its runs (seeds) with a ±1σ band, after interpolating every run onto "
    "a common grid\n"
    "over the range all of them cover. β (metric `beta`) is drawn dashed on the right axis, and "
    "the\n"
    "demonstrator's level (metric `demo_level`) as a dotted horizontal line beside a score metric\n"
    "(a name with \"score\" in it) or when --demo-key is given. A metric logged once\n"
    "per run (final_eval_score, sealed_score from scripts/evaluate.lua record=true) is drawn as\n"
    "its mean ± 1σ with error bars.\n"
    "  --runs ID,...   only these run ids (default: every run)\n"
    "  --metric KEY    metric to draw (default eval_score)\n"
    "  --x AXIS        env_steps (default), wall_s or iter\n"
    "  -o, --output F  PNG file to write (default curve.png)\n"
    "  --title T       figure title\n"
    "  --beta-key K    metric drawn on the right axis (default beta)\n"
    "  --demo-key K    metric giving the demonstrator's level (default demo_level; none: no line)\n"
    "  --group-by G    algorithm (default), experiment, name, or a stored config key such as\n"
    "                  ppo.guide_coef or fixed_beta: one curve, band and β line per value,\n"
    "                  named in the legend\n",
    plot_main};

}  // namespace tp::shell
