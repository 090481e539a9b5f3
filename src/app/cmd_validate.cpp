// sph validate SUITE --out REPORT: runs validation scenes at several resolutions and with several
// solvers, compares each run's probes with reference data (validate_checks.h) and writes a report
// folder: report.md, summary.csv, metrics.csv, curves/ and errors/ CSVs, reference/ copies of the
// data, and gnuplot scripts plots/*.gp with their PNGs when gnuplot is found. Without gnuplot
// (the GPU machine) everything but the PNGs is written and `sph validate --plot-only REPORT`
// finishes the plots later.
//
// Each run is a child `sph run` process (this executable, /proc/self/exe) writing into
// REPORT/runs/<id>/ with its log beside it: a run that fails (guard, crash, timeout) is recorded
// and the suite goes on, the path measured is exactly a user's `sph run`, and each run starts
// with a fresh device context.
#include <unistd.h>

#define TOML_HEADER_ONLY 1
#include <fmt/format.h>
#include <fmt/ranges.h>  // fmt::join (moved here in fmt 11)
#include <toml++/toml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <tuple>

#include "app/commands.h"
#include "app/run_setup.h"
#include "app/validate.h"
#include "backend/backend.h"
#include "core/build_info.h"
#include "core/config.h"
#include "core/emitters.h"
#include "core/log.h"
#include "core/scene.h"

namespace sph::app {

namespace fs = std::filesystem;

namespace {

struct ValidateArgs {
  std::string suite, out, plot_only, backend, gnuplot = "gnuplot";
  std::vector<std::string> solvers, cases;
  bool overwrite = false;
  bool dry_run = false;
  bool reanalyse = false;  // evaluate the runs already in --out again; run nothing
  int only_run = -1;       // run just this run (0-based, --dry-run order) into --out/runs
  bool count_runs = false; // print the number of runs and exit
};

// ---- suite file --------------------------------------------------------------------------------

// The scene overrides of a suite solver: "wcsph", "pcisph", "pcisph_warm" (PCISPH with
// solver.warm_start = true), or "wcsph_molteni" / "wcsph_fourtakas" (WCSPH with the continuity
// density and that density diffusion term), so that one report compares them.
constexpr const char* kSolverNames = "wcsph, pcisph, pcisph_warm, wcsph_molteni or wcsph_fourtakas";
bool knownSolver(const std::string& s) {
  return s == "wcsph" || s == "pcisph" || s == "pcisph_warm" || s == "wcsph_molteni" ||
         s == "wcsph_fourtakas";
}

std::vector<std::string> solverSets(const std::string& solver) {
  if (solver == "pcisph_warm") return {"solver.method=\"pcisph\"", "solver.warm_start=true"};
  if (solver == "wcsph_molteni" || solver == "wcsph_fourtakas")
    return {"solver.method=\"wcsph\"", "sph.density=\"continuity\"",
            fmt::format("sph.density_diffusion=\"{}\"", solver.substr(6))};
  return {fmt::format("solver.method=\"{}\"", solver)};
}

[[noreturn]] void suiteError(const std::string& path, const std::string& msg) {
  throw ConfigError(fmt::format("{}: {}", path, msg));
}

void checkKnown(const std::string& path, const toml::table& t, const std::string& where,
                const std::vector<std::string>& known) {
  for (auto&& [k, v] : t)
    if (std::find(known.begin(), known.end(), std::string(k.str())) == known.end())
      suiteError(path, fmt::format("unknown key '{}.{}'; valid keys: {}", where, k.str(),
                                   fmt::format("{}", fmt::join(known, ", "))));
}

std::string str(const std::string& path, const toml::table& t, const std::string& where,
                const char* key, const std::string& def, bool required = false) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (required) suiteError(path, fmt::format("{}.{}: missing required key", where, key));
    return def;
  }
  if (!n->is_string()) suiteError(path, fmt::format("{}.{}: expected a string", where, key));
  return n->as_string()->get();
}

double num(const std::string& path, const toml::table& t, const std::string& where,
           const char* key, double def) {
  const toml::node* n = t.get(key);
  if (!n) return def;
  if (auto i = n->as_integer()) return double(i->get());
  if (auto f = n->as_floating_point()) return f->get();
  suiteError(path, fmt::format("{}.{}: expected a number", where, key));
}

std::vector<std::string> strList(const std::string& path, const toml::table& t,
                                 const std::string& where, const char* key,
                                 const std::vector<std::string>& def) {
  const toml::node* n = t.get(key);
  if (!n) return def;
  const toml::array* a = n->as_array();
  if (!a) suiteError(path, fmt::format("{}.{}: expected a list of strings", where, key));
  std::vector<std::string> out;
  for (const auto& e : *a) {
    if (!e.is_string()) suiteError(path, fmt::format("{}.{}: expected a list of strings", where, key));
    out.push_back(e.as_string()->get());
  }
  return out;
}

Suite loadSuite(const std::string& path) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    suiteError(path, fmt::format("TOML error at line {}: {}", e.source().begin.line, e.description()));
  }
  checkKnown(path, root, "(top level)", {"suite", "case"});
  Suite s;
  s.path = path;
  const fs::path dir = fs::absolute(path).parent_path();
  const toml::table empty;
  const toml::table* st = root["suite"].as_table();
  const toml::table& su = st ? *st : empty;
  checkKnown(path, su, "suite", {"name", "description", "solvers", "backend", "timeout"});
  s.name = str(path, su, "suite", "name", fs::path(path).stem().string());
  s.description = str(path, su, "suite", "description", "");
  s.solvers = strList(path, su, "suite", "solvers", s.solvers);
  for (const auto& x : s.solvers)
    if (!knownSolver(x))
      suiteError(path, fmt::format("suite.solvers: '{}' is not {}", x, kSolverNames));
  s.backend = str(path, su, "suite", "backend", "auto");
  if (s.backend != "auto" && s.backend != "cpu" && s.backend != "cuda")
    suiteError(path, fmt::format("suite.backend: '{}' is not auto, cpu or cuda", s.backend));
  s.timeout = num(path, su, "suite", "timeout", 0);
  const toml::array* cases = root["case"].as_array();
  if (!cases || cases->empty()) suiteError(path, "at least one [[case]] is required");
  for (std::size_t i = 0; i < cases->size(); ++i) {
    const std::string w = fmt::format("case[{}]", i);
    const toml::table* ct = cases->get(i)->as_table();
    if (!ct) suiteError(path, w + ": expected a table");
    checkKnown(path, *ct, w,
               {"name", "scene", "check", "data", "spacings", "end", "set", "series", "sensor",
                "t_max", "average_from", "filter_T", "target", "density_target", "sensors_data",
                "land_margin", "settle", "min_depth", "solvers", "timeout"});
    CaseSpec c;
    c.name = str(path, *ct, w, "name", "", true);
    if (c.name.empty() || !std::all_of(c.name.begin(), c.name.end(), [](char ch) {
          return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
        }))
      suiteError(path, fmt::format("{}.name: '{}' must use only letters, digits and '_'", w, c.name));
    c.scene = (dir / str(path, *ct, w, "scene", "", true)).lexically_normal().string();
    c.check.check = str(path, *ct, w, "check", "", true);
    if (c.check.check != "surge_front" && c.check.check != "hydrostatic" &&
        c.check.check != "wall_pressure" && c.check.check != "basin_level")
      suiteError(path, fmt::format("{}.check: '{}' is not surge_front, hydrostatic, wall_pressure or "
                                   "basin_level",
                                   w, c.check.check));
    const bool needs_data = c.check.check == "surge_front" || c.check.check == "wall_pressure";
    const std::string data = str(path, *ct, w, "data", "", needs_data);
    if (!data.empty()) {
      c.check.data = (dir / data).lexically_normal().string();
      if (!fs::exists(c.check.data))
        suiteError(path, fmt::format("{}.data: file '{}' not found", w, c.check.data));
    }
    const std::string sd = str(path, *ct, w, "sensors_data", "");
    if (!sd.empty()) {
      c.check.sensors_data = (dir / sd).lexically_normal().string();
      if (!fs::exists(c.check.sensors_data))
        suiteError(path, fmt::format("{}.sensors_data: file '{}' not found", w, c.check.sensors_data));
    }
    if (!fs::exists(c.scene)) suiteError(path, fmt::format("{}.scene: file '{}' not found", w, c.scene));
    const toml::array* sp = ct->get("spacings") ? ct->get("spacings")->as_array() : nullptr;
    if (!sp || sp->empty()) suiteError(path, w + ".spacings: expected a non-empty list of numbers (m)");
    for (const auto& e : *sp) {
      const auto v = e.value<double>();
      if (!v || !(*v > 0)) suiteError(path, w + ".spacings: expected positive numbers (m)");
      c.spacings.push_back(*v);
    }
    std::sort(c.spacings.begin(), c.spacings.end(), std::greater<double>());  // coarse first
    c.end = num(path, *ct, w, "end", 0);
    c.sets = strList(path, *ct, w, "set", {});
    c.check.series = str(path, *ct, w, "series", "");
    c.check.sensor = str(path, *ct, w, "sensor", "");
    if (c.check.check == "wall_pressure" && c.check.sensor.empty())
      suiteError(path, w + ".sensor: required for check = \"wall_pressure\"");
    c.check.t_max = num(path, *ct, w, "t_max", 3.0);
    c.check.average_from = num(path, *ct, w, "average_from", 0.8);
    c.check.filter_T = num(path, *ct, w, "filter_T", 0.05);
    if (!(c.check.filter_T > 0) || c.check.filter_T > 1)
      suiteError(path, fmt::format("{}.filter_T = {:g}: expected 0 < filter_T <= 1", w,
                                   c.check.filter_T));
    c.check.target = num(path, *ct, w, "target", kNaN);
    c.check.density_target = num(path, *ct, w, "density_target", kNaN);
    c.solvers = strList(path, *ct, w, "solvers", {});
    if (ct->get("solvers") && c.solvers.empty())
      suiteError(path, w + ".solvers: expected a non-empty list (or leave it out: the suite's)");
    for (const auto& x : c.solvers)
      if (!knownSolver(x))
        suiteError(path, fmt::format("{}.solvers: '{}' is not {}", w, x, kSolverNames));
    c.timeout = num(path, *ct, w, "timeout", 0);
    if (c.timeout < 0) suiteError(path, fmt::format("{}.timeout = {:g}: expected >= 0 s", w, c.timeout));
    const bool basin = c.check.check == "basin_level";
    for (const char* k : {"land_margin", "settle", "min_depth"})
      if (!basin && ct->get(k))
        suiteError(path, fmt::format("{}.{}: only for check = \"basin_level\"", w, k));
    c.check.land_margin = num(path, *ct, w, "land_margin", kNaN);
    c.check.settle = num(path, *ct, w, "settle", kNaN);
    c.check.min_depth = num(path, *ct, w, "min_depth", 4.0);
    if (c.check.land_margin < 0 || c.check.settle < 0)  // nan (the default) passes
      suiteError(path, fmt::format("{}.{} = {:g}: expected a time >= 0 (s)", w,
                                   c.check.land_margin < 0 ? "land_margin" : "settle",
                                   c.check.land_margin < 0 ? c.check.land_margin : c.check.settle));
    if (!(c.check.min_depth >= 0))
      suiteError(path, fmt::format("{}.min_depth = {:g}: expected >= 0 (spacings)", w, c.check.min_depth));
    if (basin) {  // the scene must have what the check reads (its own spacing: the suite's vary)
      std::string why;
      try {
        why = basinSceneProblem(loadScene(c.scene, c.sets));
      } catch (const ConfigError& e) {
        why = e.what();
      }
      if (!why.empty())
        suiteError(path, fmt::format("{}: check = \"basin_level\" needs scene '{}': {}", w,
                                     fs::path(c.scene).filename().string(), why));
    }
    s.cases.push_back(std::move(c));
  }
  return s;
}

// ---- child processes ---------------------------------------------------------------------------

// This executable; /proc/self/exe itself once the file was replaced (a rebuild during a suite):
// the running binary's inode can still be executed through it.
std::string selfExe() {
  std::error_code ec;
  const std::string p = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) return "/proc/self/exe";
  const std::string deleted = " (deleted)";
  if (p.size() > deleted.size() && p.compare(p.size() - deleted.size(), deleted.size(), deleted) == 0)
    return "/proc/self/exe";
  return p;
}


// ---- report pieces -----------------------------------------------------------------------------

std::string machineText(const std::string& backend) {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  std::string cpu = "unknown";
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  std::string why;
  const int gpus = cudaDeviceCount(&why);
  const std::string gpu = gpus > 0 ? cudaDeviceName(0) : fmt::format("none ({})", why);
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  return fmt::format(
      "- host: `{}`; CPU: {} ({} hardware threads)\n- GPU: {}\n- backend of the runs: **{}**\n"
      "- sph {} (git {}), {}\n",
      host, cpu, std::thread::hardware_concurrency(), gpu, backend, SPH_VERSION, SPH_GIT_HASH, date);
}


// What would close a missed target: the observed order between the two finest resolutions and the
// spacing it predicts.
std::string closeGap(const std::vector<const RunResult*>& runs, std::size_t metric, double target) {
  std::vector<std::pair<double, double>> pts;  // (dx, error)
  for (const RunResult* r : runs)
    if (r->status == "ok" && r->check.metrics.size() > metric && std::isfinite(r->check.metrics[metric].value))
      pts.emplace_back(r->spacing, r->check.metrics[metric].value);
  if (pts.size() < 2) return "only one resolution ran; no convergence trend to extrapolate.";
  std::sort(pts.begin(), pts.end());
  const auto [dx1, e1] = pts[0];  // finest
  const auto [dx2, e2] = pts[1];
  if (!(e1 < e2) || e1 <= 0)
    return fmt::format("the error does not fall with resolution ({:.3g} at dx = {:g} m, {:.3g} at "
                       "{:g} m): refinement alone will not close it; the model (boundary "
                       "treatment, viscosity, solver) has to change.",
                       e1, dx1, e2, dx2);
  const double order = std::log(e2 / e1) / std::log(dx2 / dx1);
  const double dx_needed = dx1 * std::pow(target / e1, 1.0 / order);
  return fmt::format("the error falls with order {:.2f} between dx = {:g} and {:g} m; at that rate "
                     "dx = {:.3g} m ({:.1f}x the particles of the finest run) would reach the target.",
                     order, dx2, dx1, dx_needed, std::pow(dx1 / dx_needed, 3.0));
}

// Surge fronts: when a fitted release delay brings the error under the target, the lead is the
// start of the run (an instantaneous release against the experiment's), not the flow after it.
std::string releaseNote(const RunResult& r, const std::string& metric, double target) {
  if (metric != "front_rms") return "";
  double delay = kNaN, rms = kNaN;
  for (const auto& m : r.check.metrics) {
    if (m.name == "front_delay") delay = m.value;
    if (m.name == "front_rms_delayed") rms = m.value;
  }
  if (!std::isfinite(delay) || !std::isfinite(rms)) return "";
  return fmt::format(
      " With the release delay that fits best, dT = {:.2f}, the RMS error is {:.3g} %{}: {}", delay,
      rms, rms <= target ? " (within the target)" : "",
      rms <= target ? "the lead is the instantaneous release of the column (the experiment's "
                      "gate or diaphragm took time), so modelling the release would close it."
                    : "a release model alone would not close it.");
}

int plotOnly(const ValidateArgs& a) {
  const fs::path report = a.plot_only;
  if (!fs::exists(report / "report.md") || !fs::is_directory(report / "plots")) {
    logError(fmt::format("--plot-only: '{}' is not a report folder of sph validate (no report.md "
                         "and plots/)",
                         report.string()));
    return 2;
  }
  const std::string gp = findGnuplot(a.gnuplot);
  if (gp.empty()) {
    logError(fmt::format("--plot-only: gnuplot '{}' not found (install gnuplot-nox)", a.gnuplot));
    return 2;
  }
  const int failed = makePlots(report, gp);
  if (failed) return 1;
  finishMarkdown(report);
  logInfo(fmt::format("plots written to {}/plots; report {}/report.md complete", report.string(),
                      report.string()));
  return 0;
}

// ---- the suite ---------------------------------------------------------------------------------

RunResult runOne(const Suite& suite, const CaseSpec& c, const std::string& solver, double dx,
                 const std::string& backend, const fs::path& report, bool reanalyse) {
  RunResult r;
  r.case_name = c.name;
  r.solver = solver;
  r.spacing = dx;
  r.id = fmt::format("{}__{}__{}", c.name, solver, spacingTag(dx));
  std::vector<std::string> sets = c.sets;
  sets.push_back(fmt::format("particles.spacing={}", dx));
  for (const auto& x : solverSets(solver)) sets.push_back(x);
  sets.push_back("output.interval=0");
  if (c.end > 0) sets.push_back(fmt::format("time.end={}", c.end));
  SceneConfig cfg;
  try {
    cfg = loadScene(c.scene, sets);
    const Scene scene = buildScene(cfg);
    r.n_fluid = scene.n_fluid;
    r.n_all = scene.particles.size();
  } catch (const ConfigError& e) {
    r.status = fmt::format("scene error: {}", e.what());
    logError(fmt::format("{}: {}", r.id, e.what()));
    return r;
  }
  const fs::path dir = report / "runs" / r.id;
  const std::string log = (report / "runs" / (r.id + ".log")).string();
  // The run's outcome as the suite saw it (exit status, process wall time), kept beside its log
  // so that --reanalyse can evaluate the run again without running it.
  const fs::path outcome = report / "runs" / (r.id + ".status");
  if (reanalyse) {
    std::ifstream f(outcome);
    std::string status, wall;
    if (!std::getline(f, status) || !std::getline(f, wall)) {
      r.status = fmt::format("not run (no {} to reanalyse)", outcome.filename().string());
      logError(fmt::format("{}: --reanalyse: {} is missing", r.id, outcome.string()));
      return r;
    }
    r.status = status;
    r.process_wall = std::atof(wall.c_str());
  } else {
    std::vector<std::string> argv{selfExe(), "run", c.scene, "--out", dir.string(), "--backend",
                                  backend, "--overwrite"};
    for (const auto& s : sets) argv.insert(argv.end(), {"--set", s});
    {
      std::string cmd;
      for (const auto& x : argv) cmd += (cmd.empty() ? "" : " ") + (x.find_first_of(" \"") == std::string::npos ? x : "'" + x + "'");
      writeFile(log, "$ " + cmd + "\n");
    }
    logInfo(fmt::format("run {}: {} fluid / {} particles, dx = {:g} m", r.id, r.n_fluid, r.n_all, dx));
    const auto t0 = std::chrono::steady_clock::now();
    int code = 0;
    const double timeout = c.timeout > 0 ? c.timeout : suite.timeout;
    const std::string st = spawnAndWait(argv, log, timeout, &code);
    r.process_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (st != "ok") r.status = st == "timeout" ? fmt::format("timeout ({:g} s)", timeout) : "failed (" + st + ")";
    writeFile(outcome.string(), fmt::format("{}\n{:.3f}\n", r.status, r.process_wall));
  }
  // Whatever the run left in probes.csv is evaluated (a failed run's partial series too).
  const fs::path probes = dir / "probes.csv";
  if (!fs::exists(probes)) {
    if (r.status == "ok") r.status = "no probes.csv";
    return r;
  }
  try {
    const CsvTable t = readCsv(probes.string());
    const int ct = t.column("t"), cw = t.column("solver_wall"), cs = t.column("step");
    if (!t.rows.empty()) {
      r.sim_time = t.number(t.rows.size() - 1, ct);
      r.solver_wall = t.number(t.rows.size() - 1, cw);
      r.steps = static_cast<long long>(t.number(t.rows.size() - 1, cs));
      // Open scenes (emitters, outflow): the counts at the end, from the "fluid [1]" column.
      const double fluid_end = t.number(t.rows.size() - 1, t.column("fluid"));
      if (std::isfinite(fluid_end) && fluid_end >= 0) {
        r.n_all = r.n_all - r.n_fluid + std::size_t(fluid_end);
        r.n_fluid = std::size_t(fluid_end);
      }
    }
    const CsvTable ref = c.check.data.empty() ? CsvTable{} : readCsv(c.check.data);
    r.check = runCheck(c.check, cfg, t, ref);
    std::string text = r.check.curve_header + "\n";
    for (const auto& row : r.check.curve) {
      for (std::size_t i = 0; i < row.size(); ++i)
        text += (i ? "," : "") + (std::isnan(row[i]) ? std::string("nan") : fmt::format("{:.8g}", row[i]));
      text += "\n";
    }
    writeFile(report / "curves" / (r.id + ".csv"), text);
  } catch (const std::exception& e) {
    if (r.status == "ok") r.status = fmt::format("check error: {}", e.what());
    logError(fmt::format("{}: {}", r.id, e.what()));
  }
  std::string line = fmt::format("run {}: {} in {:.1f} s", r.id, r.status, r.process_wall);
  for (const auto& m : r.check.metrics)
    if (!std::isnan(m.target)) line += fmt::format("; {} = {} {}", m.name, fmtNum(m.value), m.unit);
  logInfo(line);
  return r;
}

std::string caseMarkdown(const CaseSpec& c, const std::vector<std::string>& solvers,
                         const std::vector<RunResult>& all) {
  std::vector<const RunResult*> runs;
  for (const auto& r : all)
    if (r.case_name == c.name) runs.push_back(&r);
  std::string md = fmt::format("\n## {}\n\nScene `{}`, check `{}`", c.name,
                               fs::path(c.scene).filename().string(), c.check.check);
  if (!c.check.data.empty()) md += fmt::format(", reference `{}`", fs::path(c.check.data).filename().string());
  md += ".\n\n";
  // Metric columns from the first run that has them.
  std::vector<Metric> names;
  for (const RunResult* r : runs)
    if (r->check.metrics.size() > names.size()) names = r->check.metrics;
  md += "| solver | dx [m] | fluid | all particles | status | steps | simulated [s] | solver wall [s] | wall s per simulated s |";
  for (const auto& m : names) md += fmt::format(" {} [{}] |", m.label, m.unit);
  md += "\n|---|---:|---:|---:|---|---:|---:|---:|---:|";
  for (std::size_t i = 0; i < names.size(); ++i) md += "---:|";
  md += "\n";
  for (const RunResult* r : runs) {
    md += fmt::format("| {} | {:g} | {} | {} | {} | {} | {} | {} | {} |", r->solver, r->spacing,
                      r->n_fluid, r->n_all, r->status, r->steps, fmtNum(r->sim_time),
                      fmtNum(r->solver_wall), fmtNum(r->wallPerSimSecond()));
    for (std::size_t i = 0; i < names.size(); ++i)
      md += " " + (i < r->check.metrics.size() ? fmtNum(r->check.metrics[i].value) : "-") + " |";
    md += "\n";
  }
  // Targets at the finest resolution that produced the metric, per solver.
  for (const auto& s : solvers) {
    std::vector<const RunResult*> mine;
    for (const RunResult* r : runs)
      if (r->solver == s) mine.push_back(r);
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (std::isnan(names[i].target)) continue;
      const RunResult* finest = nullptr;
      for (const RunResult* r : mine)
        if (r->status == "ok" && r->check.metrics.size() > i && std::isfinite(r->check.metrics[i].value) &&
            (!finest || r->spacing < finest->spacing))
          finest = r;
      const double tgt = names[i].target;
      if (!finest) {
        md += fmt::format("\n- **{}**, {} <= {:g} {}: no result (every run failed or ended early).\n",
                          s, names[i].label, tgt, names[i].unit);
        continue;
      }
      const double v = finest->check.metrics[i].value;
      if (v <= tgt)
        md += fmt::format("\n- **{}**, {} <= {:g} {}: **met** at dx = {:g} m ({:.3g} {}).\n", s,
                          names[i].label, tgt, names[i].unit, finest->spacing, v, names[i].unit);
      else
        md += fmt::format("\n- **{}**, {} <= {:g} {}: **missed** at dx = {:g} m: {:.3g} {}, {:.3g} "
                          "{} over ({:.2g}x the target); {}\n",
                          s, names[i].label, tgt, names[i].unit, finest->spacing, v, names[i].unit,
                          v - tgt, names[i].unit, v / tgt,
                          names[i].name == "density_max"
                              ? "where it is the fluid's compressibility it scales as (U / c0)^2: "
                                "raising eos.sound_speed_factor from f to f' divides it by "
                                "(f'/f)^2 and multiplies the step count by f'/f (or use an "
                                "incompressible solver); a deviation at particles next to the "
                                "walls that does not move with c0 is the boundary treatment's."
                              : closeGap(mine, i, tgt) + releaseNote(*finest, names[i].name, tgt));
    }
  }
  for (const RunResult* r : runs)
    if (!r->check.note.empty()) md += fmt::format("\n- {}: {}\n", r->id, r->check.note);
  bool any_curve = false, any_error = false;
  for (const RunResult* r : runs) {
    any_curve = any_curve || !r->check.curve.empty();
    any_error = any_error || r->hasError();
  }
  if (any_curve)
    md += fmt::format("\n![{0} against the reference](plots/{0}_quantity.png)\n", c.name);
  if (any_curve && !c.check.sensors_data.empty())
    md += fmt::format("\n![{0}: every sensor against the digitised measurements](plots/{0}_sensors.png)\n",
                      c.name);
  if (any_error)
    md += fmt::format("\n![{0}: error against wall-clock time per simulated second](plots/{0}_cost.png)\n",
                      c.name);
  if (!any_curve && !any_error) md += "\nNo plots: no run of this case produced probe data.\n";
  return md;
}

// --only-run K: the K-th run alone into REPORT/runs/ (with machine.md, written once), for a job
// array whose tasks share REPORT; `sph validate SUITE --out REPORT --reanalyse` makes the report
// afterwards. Other tasks' runs in the folder are left alone.
int runOnlyOne(const ValidateArgs& a, const Suite& suite,
               const std::vector<std::tuple<std::size_t, std::string, double>>& order,
               const std::string& backend) {
  if (std::size_t(a.only_run) >= order.size()) {
    logError(fmt::format("--only-run {}: the suite {} has {} runs (0..{})", a.only_run, a.suite,
                         order.size(), order.size() - 1));
    return 2;
  }
  if (a.out.empty()) {
    logError("sph validate --only-run: --out REPORT_FOLDER is required");
    return 2;
  }
  const fs::path report = fs::absolute(a.out);
  std::error_code ec;
  fs::create_directories(report / "runs", ec);
  if (ec) {
    logError(fmt::format("cannot create report folder '{}': {}", report.string(), ec.message()));
    return 2;
  }
  if (!fs::exists(report / "machine.md")) {  // tasks race here: each writes its own, renames
    const fs::path tmp = report / fmt::format("machine.md.{}", getpid());
    writeFile(tmp, machineText(backend));
    fs::rename(tmp, report / "machine.md", ec);
  }
  const auto& [ci, solver, dx] = order[std::size_t(a.only_run)];
  const RunResult r = runOne(suite, suite.cases[ci], solver, dx, backend, report, false);
  return r.status == "ok" ? 0 : 3;
}

int runSuite(const ValidateArgs& a) {
  Suite suite;
  try {
    suite = loadSuite(a.suite);
  } catch (const ConfigError& e) {
    logError(e.what());
    return 2;
  } catch (const std::exception& e) {
    logError(fmt::format("{}: {}", a.suite, e.what()));
    return 2;
  }
  if (!a.solvers.empty()) suite.solvers = a.solvers;
  for (const auto& x : suite.solvers)
    if (!knownSolver(x)) {
      logError(fmt::format("--solvers: '{}' is not {}", x, kSolverNames));
      return 2;
    }
  if (!a.cases.empty()) {
    std::vector<CaseSpec> keep;
    for (const auto& name : a.cases) {
      auto it = std::find_if(suite.cases.begin(), suite.cases.end(),
                             [&](const CaseSpec& c) { return c.name == name; });
      if (it == suite.cases.end()) {
        std::vector<std::string> names;
        for (const auto& c : suite.cases) names.push_back(c.name);
        logError(fmt::format("--cases: '{}' is not a case of {} (cases: {})", name, a.suite,
                             fmt::join(names, ", ")));
        return 2;
      }
      keep.push_back(*it);
    }
    suite.cases = keep;
  }
  // A case with its own solvers runs those of them that --solvers names (none: left out).
  if (!a.solvers.empty()) {
    std::vector<CaseSpec> keep;
    for (auto& c : suite.cases) {
      if (c.solvers.empty()) {
        keep.push_back(c);
        continue;
      }
      std::vector<std::string> both;
      for (const auto& x : a.solvers)
        if (std::find(c.solvers.begin(), c.solvers.end(), x) != c.solvers.end()) both.push_back(x);
      if (both.empty()) {
        logInfo(fmt::format("case {} left out: it runs only {}, --solvers names none of them", c.name,
                            fmt::join(c.solvers, ", ")));
        continue;
      }
      c.solvers = both;
      keep.push_back(c);
    }
    if (keep.empty()) {
      logError(fmt::format("--solvers {}: no case{} of {} runs any of them",
                           fmt::join(a.solvers, ","), a.cases.empty() ? "" : " chosen", a.suite));
      return 2;
    }
    suite.cases = keep;
  }
  if (!a.backend.empty()) suite.backend = a.backend;
  std::string backend = suite.backend;
  std::string why;
  if (backend == "auto") backend = cudaDeviceCount(&why) > 0 ? "cuda" : "cpu";
  // One run per job-array task (jobs/slurm/validate_array.sbatch): the runs in the order of the
  // full suite (case, solver, spacing), counted for the array's size.
  std::vector<std::tuple<std::size_t, std::string, double>> order;
  for (std::size_t ci = 0; ci < suite.cases.size(); ++ci)
    for (const auto& s : suite.solversOf(suite.cases[ci]))
      for (double dx : suite.cases[ci].spacings) order.emplace_back(ci, s, dx);
  if (a.count_runs) {
    std::printf("%zu\n", order.size());
    return 0;
  }
  if (a.only_run >= 0) return runOnlyOne(a, suite, order, backend);
  if (a.dry_run) {  // the runs and their sizes, nothing written
    int bad = 0, index = -1;
    for (const auto& c : suite.cases)
      for (const auto& s : suite.solversOf(c))
        for (double dx : c.spacings) {
          ++index;
          std::vector<std::string> sets = c.sets;
          sets.push_back(fmt::format("particles.spacing={}", dx));
          for (const auto& x : solverSets(s)) sets.push_back(x);
          if (c.end > 0) sets.push_back(fmt::format("time.end={}", c.end));
          try {
            const SceneConfig cfg = loadScene(c.scene, sets);
            const Scene sc = buildScene(cfg);
            // Emitters: what they add by time.end (the fluid the run ends with, less outflow).
            long long emitted = 0;
            for (std::size_t k = 0; k < cfg.emitters.size(); ++k)
              emitted += (long long)sc.nozzles[k].perLayer() *
                         layersBy(cfg.emitters[k], sc.nozzles[k], cfg.end_time);
            logInfo(fmt::format("[{}] {}__{}__{}: {} fluid, {} particles{}, t_end {} s, backend {}",
                                index, c.name, s, spacingTag(dx), sc.n_fluid, sc.particles.size(),
                                emitted ? fmt::format(" (+{} emitted by t_end)", emitted) : "",
                                cfg.end_time, backend));
          } catch (const ConfigError& e) {
            logError(fmt::format("{}__{}__{}: {}", c.name, s, spacingTag(dx), e.what()));
            ++bad;
          }
        }
    return bad ? 2 : 0;
  }
  if (a.out.empty()) {
    logError("sph validate: --out REPORT_FOLDER is required");
    return 2;
  }
  const fs::path report = fs::absolute(a.out);
  std::error_code ec;
  std::string machine;
  if (a.reanalyse) {
    // Everything but runs/ (and machine.md) is made again from the runs' probes.csv.
    std::ifstream f(report / "machine.md");
    if (!fs::is_directory(report / "runs", ec) || !f) {
      logError(fmt::format("--reanalyse: '{}' is not a report folder of sph validate with runs/ "
                           "and machine.md",
                           report.string()));
      return 2;
    }
    machine.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    for (const char* sub : {"curves", "errors", "plots", "reference"}) fs::remove_all(report / sub, ec);
    for (const char* f : {"report.md", "summary.csv", "metrics.csv"}) fs::remove(report / f, ec);
  } else if (fs::exists(report, ec) && !fs::is_empty(report, ec)) {
    if (!a.overwrite) {
      logError(fmt::format("report folder '{}' is not empty; pass --overwrite or choose another --out",
                           report.string()));
      return 2;
    }
    for (const char* sub : {"runs", "curves", "errors", "plots", "reference"}) fs::remove_all(report / sub, ec);
    for (const char* f : {"report.md", "summary.csv", "metrics.csv"}) fs::remove(report / f, ec);
  }
  fs::create_directories(report / "runs", ec);
  if (ec) {
    logError(fmt::format("cannot create report folder '{}': {}", report.string(), ec.message()));
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<RunResult> results;
  for (const auto& c : suite.cases)
    for (const auto& s : suite.solversOf(c))
      for (double dx : c.spacings)
        results.push_back(runOne(suite, c, s, dx, backend, report, a.reanalyse));
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (a.reanalyse) {
    total = 0;
    for (const auto& r : results) total += r.process_wall;
  }

  // CSVs.
  std::string summary =
      "case,solver,spacing [m],fluid particles,all particles,status,steps,simulated [s],solver "
      "wall [s],wall per simulated second [s/s],process wall [s],primary error,primary error "
      "value,unit\n";
  std::string metrics = "case,solver,spacing [m],metric,value,unit,target\n";
  for (const auto& r : results) {
    const Metric m = r.check.metrics.empty() ? Metric{} : r.check.metrics.front();
    std::string status = r.status;
    std::replace(status.begin(), status.end(), ',', ';');
    std::replace(status.begin(), status.end(), '\n', ' ');
    summary += fmt::format("{},{},{:g},{},{},{},{},{},{},{},{:.3f},{},{},{}\n", r.case_name, r.solver,
                           r.spacing, r.n_fluid, r.n_all, status, r.steps, fmtNum(r.sim_time, 8),
                           fmtNum(r.solver_wall, 8), fmtNum(r.wallPerSimSecond(), 6),
                           r.process_wall, m.name, fmtNum(m.value, 6), m.unit);
    for (const auto& x : r.check.metrics)
      metrics += fmt::format("{},{},{:g},{},{},{},{}\n", r.case_name, r.solver, r.spacing, x.name,
                             fmtNum(x.value, 6), x.unit, fmtNum(x.target, 6));
  }
  writeFile(report / "summary.csv", summary);
  writeFile(report / "metrics.csv", metrics);

  // Reference copies, error-vs-cost series and plot scripts per case.
  for (const auto& c : suite.cases) {
    std::vector<const RunResult*> ok;
    for (const auto& r : results)
      if (r.case_name == c.name && !r.check.curve.empty()) ok.push_back(&r);
    if (!c.check.data.empty()) {
      fs::create_directories(report / "reference");
      fs::copy_file(c.check.data, report / "reference" / fs::path(c.check.data).filename(),
                    fs::copy_options::overwrite_existing, ec);
      writeReferencePoints(c, readCsv(c.check.data), report / "reference" / (c.name + "_points.csv"));
    }
    if (!c.check.sensors_data.empty() && !ok.empty()) {
      fs::copy_file(c.check.sensors_data, report / "reference" / fs::path(c.check.sensors_data).filename(),
                    fs::copy_options::overwrite_existing, ec);
      const std::string gp = sensorsPlot(c, readCsv(c.check.sensors_data), ok, report / "reference");
      if (!gp.empty()) writeFile(report / "plots" / (c.name + "_sensors.gp"), gp);
    }
    Metric primary;
    for (const RunResult* r : ok)
      if (!r->check.metrics.empty()) primary = r->check.metrics.front();
    for (const auto& s : suite.solversOf(c)) {
      std::string text = "wall per simulated second [s/s],error [" + primary.unit + "],spacing [m],fluid particles\n";
      for (const RunResult* r : ok)
        if (r->solver == s && r->hasError())
          text += fmt::format("{:.6g},{:.6g},{:g},{}\n", r->wallPerSimSecond(), r->check.metrics[0].value,
                              r->spacing, r->n_fluid);
      writeFile(report / "errors" / (c.name + "__" + s + ".csv"), text);
    }
    // Plots only where there is something to draw (gnuplot fails on an empty plot).
    std::vector<std::string> with_points;
    for (const auto& s : suite.solversOf(c))
      for (const RunResult* r : ok)
        if (r->solver == s && r->hasError()) {
          with_points.push_back(s);
          break;
        }
    if (!ok.empty()) writeFile(report / "plots" / (c.name + "_quantity.gp"), quantityPlot(c, ok));
    if (!with_points.empty())
      writeFile(report / "plots" / (c.name + "_cost.gp"), costPlot(c, primary, with_points));
  }

  // Markdown.
  const std::string gnuplot = findGnuplot(a.gnuplot);
  int failed_plots = -1;
  if (!gnuplot.empty()) failed_plots = makePlots(report, gnuplot);
  int failed_runs = 0;
  for (const auto& r : results) failed_runs += r.status != "ok";
  std::string md = fmt::format("# Validation report: suite `{}`\n\n{}\n", suite.name,
                               suite.description.empty() ? "" : suite.description + "\n");
  if (failed_plots != 0)
    md += fmt::format("{}\n> **Plots not made yet**: {}. The gnuplot scripts are in plots/; run "
                      "`sph validate --plot-only {}` where gnuplot (gnuplot-nox) is installed to make "
                      "the PNGs and drop this note.\n{}\n",
                      kPlotsMissingBegin,
                      gnuplot.empty() ? fmt::format("gnuplot ('{}') was not found on this machine", a.gnuplot)
                                      : fmt::format("{} gnuplot script(s) failed", failed_plots),
                      a.out, kPlotsMissingEnd);
  if (!a.reanalyse) {
    machine = machineText(backend);
    writeFile(report / "machine.md", machine);
  }
  md += "\n## Machine\n\n" + machine;
  if (a.reanalyse)
    md += fmt::format("- evaluated again from the runs' probes.csv by sph {} (git {}) with "
                      "`--reanalyse`\n",
                      SPH_VERSION, SPH_GIT_HASH);
  md += fmt::format("- suite file: `{}`; solvers: {}; {} runs ({} failed) in {:.0f} s\n",
                    fs::path(suite.path).filename().string(), fmt::join(suite.solvers, ", "),
                    results.size(), failed_runs, total);
  std::string cmdline = "sph validate " + a.suite + " --out " + a.out;
  if (!a.solvers.empty()) cmdline += fmt::format(" --solvers {}", fmt::join(a.solvers, ","));
  if (!a.cases.empty()) cmdline += fmt::format(" --cases {}", fmt::join(a.cases, ","));
  if (!a.backend.empty()) cmdline += " --backend " + a.backend;
  if (a.reanalyse) cmdline += " --reanalyse";
  md += fmt::format("- command: `{}` (each run's own `sph run` command line heads its log in runs/)\n",
                    cmdline);
  md += "\nTimes: *solver wall* is the run's stepping time from its probes.csv (probe sampling "
        "excluded); *wall s per simulated s* divides it by the simulated time reached. Errors are in "
        "summary.csv and metrics.csv; each run's probes.csv, scene.toml and log are under runs/.\n";
  for (const auto& c : suite.cases) md += caseMarkdown(c, suite.solversOf(c), results);
  writeFile(report / "report.md", md);
  logInfo(fmt::format("report written to {}/report.md ({} runs, {} failed{})", report.string(),
                      results.size(), failed_runs,
                      gnuplot.empty() ? "; gnuplot not found: run sph validate --plot-only later" : ""));
  return failed_runs ? 3 : 0;
}

}  // namespace

std::function<int()> addValidateCommand(CLI::App& app) {
  auto a = std::make_shared<ValidateArgs>();
  auto* cmd = app.add_subcommand(
      "validate",
      "Run a validation suite (TOML) at several resolutions and solvers and write a report folder");
  cmd->add_option("suite", a->suite, "Suite file, e.g. configs/validation/suite_ci.toml");
  cmd->add_option("--out", a->out, "Report folder (report.md, CSVs, plots/)");
  cmd->add_option("--solvers", a->solvers, "Solvers to run (overrides suite.solvers): wcsph, pcisph, pcisph_warm (PCISPH with "
                  "solver.warm_start), wcsph_molteni, wcsph_fourtakas (WCSPH with the continuity "
                  "density and that density diffusion)")
      ->delimiter(',');
  cmd->add_option("--cases", a->cases, "Run only these cases of the suite (comma-separated names)")
      ->delimiter(',');
  cmd->add_option("--backend", a->backend, "auto, cpu or cuda (overrides suite.backend)")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  cmd->add_option("--gnuplot", a->gnuplot, "gnuplot executable (default: gnuplot on the PATH)");
  cmd->add_option("--plot-only", a->plot_only,
                  "Only make the PNGs of an existing report folder and finish its report.md");
  cmd->add_flag("--overwrite", a->overwrite, "Replace the results in an existing report folder");
  cmd->add_flag("--dry-run", a->dry_run, "List the runs with their particle counts; run nothing");
  cmd->add_option("--only-run", a->only_run,
                  "Run only run K (0-based, the [K] of --dry-run) into --out/runs, no report: one "
                  "task of a job array; --reanalyse makes the report afterwards");
  cmd->add_flag("--count-runs", a->count_runs, "Print the number of runs of the suite; run nothing");
  cmd->add_flag("--reanalyse", a->reanalyse,
                "Run nothing: evaluate the runs already in --out (runs/) again and rewrite the "
                "report, CSVs and plots (e.g. runs fetched from the GPU machine)");
  cmd->footer(
      "Suite file: [suite] name, description, solvers, backend, timeout (s per run); one [[case]]\n"
      "per scene: name, scene (path relative to the suite), check = surge_front | hydrostatic |\n"
      "wall_pressure | basin_level, data (reference CSV), spacings (m), end (time.end, s), set\n"
      "(extra --set overrides), solvers (the case's own), timeout (s per run), series, sensor,\n"
      "sensors_data, t_max, average_from, filter_T, land_margin, settle, min_depth, target,\n"
      "density_target (%).\n"
      "Exit status: 0 all runs finished, 3 some run failed (the report says which), 2 bad input.");
  return [a]() {
    if (!a->plot_only.empty()) return plotOnly(*a);
    if (a->suite.empty()) {
      logError("sph validate: give a suite file (or --plot-only REPORT_FOLDER)");
      return 2;
    }
    return runSuite(*a);
  };
}

}  // namespace sph::app
