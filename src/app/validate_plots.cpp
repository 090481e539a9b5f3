// Child processes, gnuplot scripts and plots of `sph validate`; see validate.h.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "app/validate.h"
#include "core/log.h"

extern char** environ;

namespace sph::app {

namespace fs = std::filesystem;

std::string spawnAndWait(const std::vector<std::string>& argv, const std::string& log,
                         double timeout, int* code, const std::string& cwd) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = argv[0].find('/') == std::string::npos
                     ? posix_spawnp(&pid, argv[0].c_str(), &fa, nullptr, args.data(), environ)
                     : posix_spawn(&pid, argv[0].c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  *code = -1;
  if (rc != 0) return fmt::format("cannot start {}: {}", argv[0], std::strerror(rc));
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  bool timed_out = false;
  while (true) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0) return fmt::format("waitpid: {}", std::strerror(errno));
    if (!timed_out && timeout > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout) {
      kill(pid, SIGTERM);  // sph run checkpoints nothing here; it stops after the current step
      timed_out = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (timed_out) return "timeout";
  if (WIFEXITED(status)) {
    *code = WEXITSTATUS(status);
    return *code == 0 ? "ok" : fmt::format("exit {}", *code);
  }
  if (WIFSIGNALED(status)) return fmt::format("signal {}", WTERMSIG(status));
  return "unknown wait status";
}

std::string findGnuplot(const std::string& name) {
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string d;
  while (std::getline(ss, d, ':')) {
    const std::string p = d + "/" + name;
    if (!d.empty() && access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

std::string fmtNum(double v, int digits) {
  if (std::isnan(v)) return "-";
  return fmt::format("{:.{}g}", v, digits);
}

std::string spacingTag(double dx) { return fmt::format("dx{:g}", dx); }

void writeFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream f(p);
  f << text;
  if (!f) throw std::runtime_error(fmt::format("cannot write '{}'", p.string()));
}

std::string gpHead(const std::string& png, const std::string& title, const std::string& xl,
                   const std::string& yl) {
  return fmt::format(
      "# gnuplot script written by sph validate; run from this folder: gnuplot {}.gp\n"
      "set terminal pngcairo size 960,640 enhanced font 'Sans,11'\nset output '{}.png'\n"
      "set datafile separator ','\nset datafile missing 'nan'\nset title \"{}\" noenhanced\n"
      "set xlabel \"{}\"\nset ylabel \"{}\"\nset grid\nset key left top noenhanced\n",
      png, png, title, xl, yl);
}

// The reference points of a case as plain CSV for gnuplot (series filtered).
void writeReferencePoints(const CaseSpec& c, const CsvTable& ref, const fs::path& out) {
  std::string text;
  if (c.check.check == "surge_front") {
    text = "T,Z\n";
    const int rs = ref.column("series"), rT = ref.column("T"), rZ = ref.column("Z");
    for (std::size_t i = 0; i < ref.rows.size(); ++i) {
      if (!c.check.series.empty() && rs >= 0 && ref.rows[i][std::size_t(rs)] != c.check.series) continue;
      text += fmt::format("{},{}\n", ref.number(i, rT), ref.number(i, rZ));
    }
  } else if (c.check.check == "wall_pressure") {
    text = "T,p2_5,median,p97_5\n";
    for (std::size_t i = 0; i < ref.rows.size(); ++i)
      text += fmt::format("{},{},{},{}\n", ref.number(i, 0), ref.number(i, 1), ref.number(i, 2),
                          ref.number(i, 3));
  }
  if (!text.empty()) writeFile(out, text);
}

// basin_level: two panels, the level (gauges' mean, and the model dashed) and its relative error
// at the samples compared (phase 1 filling, 2 after the jet) with the target band.
static std::string basinPlot(const CaseSpec& c, const std::vector<const RunResult*>& runs) {
  std::string gp = fmt::format(
      "# gnuplot script written by sph validate; run from this folder: gnuplot {0}_quantity.gp\n"
      "set terminal pngcairo size 960,960 enhanced font 'Sans,11'\nset output '{0}_quantity.png'\n"
      "set datafile separator ','\nset datafile missing 'nan'\nset grid\nset key left top noenhanced\n"
      "set multiplot layout 2,1\n"
      "set title \"{0}: mean gauge level against (V_out - V_removed - V_air) / A\" noenhanced\n"
      "set xlabel \"t [s]\"\nset ylabel \"h [m]\"\n",
      c.name);
  std::vector<std::string> items;
  int k = 0;
  for (const RunResult* r : runs) {
    ++k;
    items.push_back(fmt::format("'../curves/{}.csv' using 1:3 with lines lw 2 lc {} title '{} dx={:g} m "
                                "gauges'",
                                r->id, k, r->solver, r->spacing));
    items.push_back(fmt::format("'../curves/{}.csv' using 1:2 with lines lw 1 dt 2 lc {} title 'model'",
                                r->id, k));
  }
  gp += "plot " + fmt::format("{}", fmt::join(items, ", \\\n     ")) + "\n";
  gp += fmt::format("set title \"{}: (h - h_model) / h_model at the samples compared\" noenhanced\n"
                    "set ylabel \"error [%]\"\nset key right top\n",
                    c.name);
  items.clear();
  k = 0;
  for (const RunResult* r : runs) {
    ++k;
    items.push_back(fmt::format("'../curves/{}.csv' using 1:($5 > 0 ? $4 : 1/0) with points pt 7 ps 0.4 "
                                "lc {} title '{} dx={:g} m'",
                                r->id, k, r->solver, r->spacing));
  }
  if (!std::isnan(c.check.target))
    for (double sgn : {1.0, -1.0})
      items.push_back(fmt::format("{:g} with lines dt 2 lc rgb 'red' {}", sgn * c.check.target,
                                  sgn > 0 ? fmt::format("title 'target +-{:g} %'", c.check.target)
                                          : std::string("notitle")));
  gp += "plot " + fmt::format("{}", fmt::join(items, ", \\\n     ")) + "\n";
  return gp + "unset multiplot\n";
}

std::string quantityPlot(const CaseSpec& c, const std::vector<const RunResult*>& runs) {
  if (c.check.check == "basin_level") return basinPlot(c, runs);
  std::string gp;
  std::vector<std::string> items;
  if (c.check.check == "surge_front") {
    gp = gpHead(c.name + "_quantity", c.name + ": surge front", "T = t sqrt(2g/a)", "Z = x / a");
    gp += fmt::format("set xrange [0:{}]\n", c.check.t_max + 0.5);
    items.push_back(fmt::format("'../reference/{}_points.csv' using 1:2 with points pt 7 ps 1.3 "
                                "lc rgb 'black' title 'measured{}'",
                                c.name, c.check.series.empty() ? "" : " (" + c.check.series + ")"));
    for (const RunResult* r : runs)
      items.push_back(fmt::format("'../curves/{}.csv' using 1:2 with lines lw 2 title '{} dx={:g} m ({} fluid)'",
                                  r->id, r->solver, r->spacing, r->n_fluid));
  } else if (c.check.check == "hydrostatic") {
    gp = gpHead(c.name + "_quantity", c.name + ": time-averaged pressure against depth",
                "p [Pa]", "z [m]");
    gp += "set key right top\n";
    if (!runs.empty())
      items.push_back(fmt::format("'../curves/{}.csv' using 3:1 with lines lw 2 lc rgb 'black' "
                                  "title 'rho0 g (H - z)'",
                                  runs.front()->id));
    for (const RunResult* r : runs)
      items.push_back(fmt::format("'../curves/{}.csv' using 2:1 with linespoints pt 7 title '{} dx={:g} m'",
                                  r->id, r->solver, r->spacing));
  } else {
    gp = gpHead(c.name + "_quantity",
                c.name + ": wall pressure at " + c.check.sensor + " (P clipped to -0.5..8)",
                "T = t sqrt(g/H)", "P = p / (rho0 g H)");
    // Fixed range: single-sample spikes (or a diverged run) would flatten the measured curves.
    gp += "set xrange [0:7]\nset yrange [-0.5:8]\nset key right top\n";
    items.push_back(fmt::format("'../reference/{}_points.csv' using 1:2:4 with filledcurves "
                                "fc rgb '#c0c0c0' title 'measured 2.5-97.5 %'",
                                c.name));
    items.push_back(fmt::format("'../reference/{}_points.csv' using 1:3 with lines lw 2 lc rgb "
                                "'black' title 'measured median'",
                                c.name));
    for (const RunResult* r : runs) {
      // The sensor's column in the curve: T, then the pressure probes in scene order.
      items.push_back(fmt::format("'../curves/{}.csv' using 1:(column('{}')) with lines lw 1.5 "
                                  "title '{} dx={:g} m'",
                                  r->id, c.check.sensor, r->solver, r->spacing));
    }
  }
  gp += "plot " + fmt::format("{}", fmt::join(items, ", \\\n     ")) + "\n";
  return gp;
}

std::string costPlot(const CaseSpec& c, const Metric& m, const std::vector<std::string>& solvers) {
  std::string gp = gpHead(c.name + "_cost", c.name + ": " + m.label + " against cost",
                          "wall-clock seconds per simulated second", m.label + " [" + m.unit + "]");
  // Log-log, as convergence plots are: errors of one case span decades (a diverged run's too).
  gp += "set logscale xy\nset key right top\nset offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05\n";
  std::vector<std::string> items;
  for (const auto& s : solvers) {
    items.push_back(fmt::format("'../errors/{}__{}.csv' using 1:2 with linespoints lw 2 pt 7 ps 1.5 title '{}'",
                                c.name, s, s));
    items.push_back(fmt::format("'../errors/{}__{}.csv' using 1:2:(sprintf('%d', $4)) with labels "
                                "offset char 1,1 font ',9' notitle",
                                c.name, s));
  }
  if (!std::isnan(m.target))
    items.push_back(fmt::format("{} with lines dt 2 lc rgb 'red' title 'target {:g} {}'", m.target,
                                m.target, m.unit));
  gp += "plot " + fmt::format("{}", fmt::join(items, ", \\\n     ")) + "\n";
  return gp;
}

std::string sensorsPlot(const CaseSpec& c, const CsvTable& digitised,
                        const std::vector<const RunResult*>& runs, const fs::path& ref_dir) {
  if (runs.empty() || digitised.header.size() < 3) return "";
  std::vector<std::string> series;
  std::map<std::string, std::string> text;
  for (std::size_t i = 0; i < digitised.rows.size(); ++i) {
    const std::string& s = digitised.rows[i][0];
    if (!text.count(s)) series.push_back(s), text[s] = "T,P\n";
    text[s] += fmt::format("{},{}\n", digitised.number(i, 1), digitised.number(i, 2));
  }
  std::vector<std::string> used;
  const std::string& head = runs.front()->check.curve_header;
  for (const auto& s : series)
    if (head.find("," + s) != std::string::npos) used.push_back(s);
  if (used.empty()) return "";
  std::string gp = fmt::format(
      "# gnuplot script written by sph validate; run from this folder: gnuplot {0}_sensors.gp\n"
      "set terminal pngcairo size 960,{1} enhanced font 'Sans,10'\nset output '{0}_sensors.png'\n"
      "set datafile separator ','\nset datafile missing 'nan'\nset grid\nset key right top noenhanced\n"
      "set xrange [0:7]\nset yrange [-0.5:8]\nset multiplot layout {2},1\n",
      c.name, 320 * used.size(), used.size());
  for (const auto& s : used) {
    writeFile(ref_dir / (c.name + "__" + s + ".csv"), text[s]);
    gp += fmt::format("set title \"{}: {}\" noenhanced\nset xlabel \"T = t sqrt(g/H)\"\n"
                      "set ylabel \"P = p / (rho0 g H)\"\n",
                      c.name, s);
    std::vector<std::string> items{fmt::format(
        "'../reference/{}__{}.csv' using 1:2 with linespoints pt 7 ps 0.6 lc rgb 'black' title "
        "'measured (digitised)'",
        c.name, s)};
    for (const RunResult* r : runs)
      items.push_back(fmt::format("'../curves/{}.csv' using 1:(column('{}')) with lines title '{} dx={:g} m'",
                                  r->id, s, r->solver, r->spacing));
    gp += "plot " + fmt::format("{}", fmt::join(items, ", \\\n     ")) + "\n";
  }
  return gp + "unset multiplot\n";
}

const char* const kPlotsMissingBegin = "<!-- plots-missing -->";
const char* const kPlotsMissingEnd = "<!-- /plots-missing -->";

// Runs every plots/*.gp; returns the number that failed (messages logged).
int makePlots(const fs::path& report, const std::string& gnuplot) {
  int failed = 0;
  std::vector<fs::path> scripts;
  for (const auto& e : fs::directory_iterator(report / "plots"))
    if (e.path().extension() == ".gp") scripts.push_back(e.path());
  std::sort(scripts.begin(), scripts.end());
  for (const auto& s : scripts) {
    int code = 0;
    const std::string st = spawnAndWait({gnuplot, s.filename().string()},
                                        (report / "plots" / "gnuplot.log").string(), 120, &code,
                                        (report / "plots").string());
    fs::path png = s;
    png.replace_extension(".png");
    if (st != "ok" || !fs::exists(png)) {
      logError(fmt::format("gnuplot failed on {} ({}); see plots/gnuplot.log", s.string(), st));
      ++failed;
    }
  }
  return failed;
}

// Removes the "plots missing" note from report.md once the PNGs exist.
void finishMarkdown(const fs::path& report) {
  std::ifstream f(report / "report.md");
  std::stringstream ss;
  ss << f.rdbuf();
  std::string md = ss.str();
  const auto b = md.find(kPlotsMissingBegin);
  const auto e = md.find(kPlotsMissingEnd);
  if (b != std::string::npos && e != std::string::npos && e > b)
    md.erase(b, e + std::strlen(kPlotsMissingEnd) - b + 1);
  writeFile(report / "report.md", md);
}

}  // namespace sph::app
