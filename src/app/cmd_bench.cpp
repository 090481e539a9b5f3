// sph bench: the paper's dam break (section 5, Tables 1-2) at several particle counts. Per size:
// warm-up steps, then timed steps (CUDA events per stage through the backend's stage timing,
// wall clock for the full step), median over repeats; one table row and one JSON record each.
// The fluid column is square, n_x = n_y, n_z / n_x = 28 / 24 like the paper's columns
// (24x24x28 = 16,128 ... 60x60x71 = 255,600), in the tank of configs/dam_break.toml; the
// spacing is set so that the column keeps the scene's footprint width.
// Probes (issue 18): after the timed steps, the cost of one probe sample (solver/probes.h) of
// the scene's probes, or of a built-in set like configs/validation/lobovsky.toml's placed on the
// tank (addBenchProbes), through the backend (Backend::sampleProbes: on the GPU only the sample's
// words and terms are copied) and, for comparison, through a full snapshot; beside the step.
#include <omp.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <new>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/frames.h"
#include "app/run_setup.h"
#include "core/config.h"
#include "core/log.h"
#include "solver/probes.h"
#include "solver/solver.h"
#ifdef SPH_HAVE_EGL
#include "render/frame_renderer.h"
#endif

namespace sph::app {

namespace {

const char* const kStages[] = {"keys+sort",      "blocks",         "density",      "forces+integrate",
                               "surface",        "pcisph predict", "pcisph density", "pcisph forces"};

struct BenchArgs {
  std::string backend = "auto";
  std::string sizes;
  std::string scene;
  std::string geometry;    // "column" | "scene"; empty: column for the default scene
  std::string scene_path;  // the scene file read (set when the command runs)
  std::vector<std::string> sets;
  int steps = 20;
  int warmup = 5;
  int repeats = 3;
  std::string kernel;
  double h_factor = 0;
  int block = 16;
  int tpp = 2;
  std::string prune = "on";  // CUDA: stage only the candidates within R of the piece's box
  std::string json;
  std::string solver;      // solver.method override
  double viscosity = -1;   // physics.viscosity_alpha override (< 0: the scene's)
  bool render = false;            // --render: the rendering stages instead of the physics
  std::string field_sizes = "64,128,256";
  int frames = 10;
  int width = 1920, height = 1080;
  bool fixed_step = false;      // --fixed-step: the raycast without empty-space skipping
  std::string probes = "auto";  // auto | none
};

long long parseSize(std::string s) {
  double mult = 1;
  if (!s.empty() && (s.back() == 'k' || s.back() == 'K')) mult = 1e3, s.pop_back();
  else if (!s.empty() && (s.back() == 'm' || s.back() == 'M')) mult = 1e6, s.pop_back();
  std::size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(s, &pos);
  } catch (...) {
    pos = 0;
  }
  if (pos != s.size() || !(v * mult >= 1))
    throw ConfigError(fmt::format("--sizes: '{}' is not a particle count (e.g. 16128, 1M)", s));
  return (long long)std::llround(v * mult);
}

std::vector<long long> parseSizes(const std::string& list) {
  std::vector<long long> out;
  std::size_t b = 0;
  while (b <= list.size()) {
    const std::size_t e = std::min(list.find(',', b), list.size());
    if (e > b) out.push_back(parseSize(list.substr(b, e - b)));
    b = e + 1;
  }
  return out;
}

// The scene for a target fluid count. Geometry "column": the tank and domain of the scene file,
// a square column in the first fluid block's corner (the paper's counts: 24 x 24 x 28 = 16128 ...).
// Geometry "scene": the scene as written (tank, obstacles, every fluid block) at the spacing that
// gives about `target` fluid particles, dx = cbrt(fluid volume / target); nx = nz = 0 then.
SceneConfig sizedScene(const SceneConfig& base, long long target, long long& nx, long long& nz,
                       const std::string& geometry, const std::string& path) {
  SceneConfig c = base;
  if (base.fluids.empty())
    throw ConfigError(fmt::format(
        "sph bench: {} has no [[fluid]] block to size to {} fluid particles (a scene that starts "
        "empty, filled by its emitters, is timed with `sph run`: its progress line prints "
        "steps/s)",
        path, target));
  if (geometry == "scene") {
    double volume = 0;
    for (const FluidBlock& f : base.fluids)
      volume += (f.box.max[0] - f.box.min[0]) * (f.box.max[1] - f.box.min[1]) *
                (f.box.max[2] - f.box.min[2]);
    nx = nz = 0;
    // The lattice count falls as dx grows: bisect around cbrt(V / n) for the dx whose count
    // (the blocks' lattices, before obstacles and overlaps take sites out) is nearest the target.
    auto count = [&](double dx) {
      long long n = 0;
      for (const FluidBlock& f : base.fluids)
        n += latticeCount(f.box.min[0], f.box.max[0], dx) *
             latticeCount(f.box.min[1], f.box.max[1], dx) *
             latticeCount(f.box.min[2], f.box.max[2], dx);
      return n;
    };
    const double dx0 = std::cbrt(volume / double(target));
    double lo = 0.5 * dx0, hi = 2.0 * dx0;  // count(lo) >= target > count(hi)
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      (count(mid) >= target ? lo : hi) = mid;
    }
    c.spacing = std::llabs(count(lo) - target) <= std::llabs(count(hi) - target) ? lo : hi;
    c.output_interval = 0;
    c.name = fmt::format("{}_{}", base.name, target);
    return c;
  }
  nx = std::max(1LL, (long long)std::llround(std::cbrt(double(target) * 24.0 / 28.0)));
  nz = std::max(1LL, (long long)std::llround(double(target) / double(nx * nx)));
  const auto& f = base.fluids.at(0);
  const double width = std::min(f.box.max[0] - f.box.min[0], f.box.max[1] - f.box.min[1]);
  const double dx = width / double(nx);
  c.spacing = dx;
  FluidBlock col = f;
  col.box.max = {f.box.min[0] + (double(nx) + 0.5) * dx, f.box.min[1] + (double(nx) + 0.5) * dx,
                 f.box.min[2] + (double(nz) + 0.5) * dx};
  c.fluids = {col};
  c.output_interval = 0;
  c.name = fmt::format("dam_break_{}", target);
  return c;
}

// The probes timed when the scene has none: Lobovsky et al.'s set (configs/validation/
// lobovsky.toml) placed on the tank: wall pressure probes on the far wall's inner face at 1, 5,
// 10 and 27 % of the column height H (Lobovsky's 3, 15, 30 and 80 mm of 300 mm), a sensor disc
// of 4 spacings on the near wall at H / 4, a velocity probe on the floor mid-tank, "fraction"
// gauges near the far wall and through the column, a "highest" one through the column, the
// surge front below H / 10 and the density statistics. Only the samples read them.
void addBenchProbes(SceneConfig& c) {
  const BoxRegion tank = c.has_container ? c.container : c.domain;
  const BoxRegion& f = c.fluids.at(0).box;
  const double h = f.max[2] - f.min[2], y = 0.5 * (f.min[1] + f.max[1]), z0 = tank.min[2];
  const double x_mid = 0.5 * (f.min[0] + f.max[0]);
  auto probe = [&](const std::string& name, Vec3d at, const char* quantity, double diameter) {
    PointProbe p;
    p.name = name;
    p.position = at;
    p.quantity = quantity;
    p.diameter = diameter;
    c.probes.push_back(p);
  };
  const double heights[] = {0.01, 0.05, 0.1, 0.267};
  for (int k = 0; k < 4; ++k)
    probe(fmt::format("sensor{}", k + 1), {tank.max[0], y, z0 + heights[k] * h}, "pressure", 0);
  probe("disc", {tank.min[0], y, z0 + 0.25 * h}, "pressure", 4 * c.spacing);
  probe("u_floor", {0.5 * (tank.min[0] + tank.max[0]), y, z0 + 0.033 * h}, "velocity", 0);
  auto gauge = [&](const std::string& name, double x, const char* method) {
    HeightGauge g;
    g.name = name;
    g.x = x;
    g.y = y;
    g.z0 = z0;
    g.method = method;
    c.gauges.push_back(g);
  };
  gauge("H_wall", tank.max[0] - 0.0373 * (tank.max[0] - tank.min[0]), "fraction");
  gauge("H_column", x_mid, "fraction");
  gauge("top_column", x_mid, "highest");
  c.surge_front = true;
  c.front_origin = tank.min;
  c.front_direction = {1, 0, 0};
  c.front_max_height = 0.1 * h;
  c.density_stats = true;
}

bool hasProbes(const SceneConfig& c) {
  return !c.probes.empty() || !c.gauges.empty() || c.surge_front || c.density_stats;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

std::string cpuName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto p = line.find(':');
      if (p != std::string::npos)
        return fmt::format("{} ({} threads)", line.substr(p + 2), omp_get_max_threads());
    }
  return fmt::format("CPU ({} threads)", omp_get_max_threads());
}

std::string jsonEscape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '"' || ch == '\\') o += '\\', o += ch;
    else if ((unsigned char)ch < 0x20) o += fmt::format("\\u{:04x}", int(ch));
    else o += ch;
  }
  return o;
}

std::string jsonNumber(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : "null"; }

struct Record {
  long long target = 0;
  std::string status = "ok";
  std::size_t fluid = 0, boundary = 0;
  long long nx = 0, nz = 0;
  double spacing = 0;
  std::map<std::string, double> stage_ms;
  double step_ms = 0, surface_wall_ms = 0;
  double mean_neighbours = 0, mean_candidates = 0, mean_staged = 0;
  std::size_t memory = 0, pieces = 0;
  PcisphStats pcisph;  // iterations over the timed steps (PCISPH only)
  // Probes: "scene", "built-in" or "none"; per sample ms through the backend and through a
  // snapshot, bytes copied (the backend's "probes" transfers), terms, and whether both paths
  // gave the same bits.
  std::string probe_set = "none";
  std::size_t probe_columns = 0, probe_points = 0, probe_terms = 0;
  double probe_ms = 0, probe_snapshot_ms = 0, probe_bytes = 0;
  bool probe_match = false;

  std::size_t particles() const { return fluid + boundary; }
  double stepsPerS() const { return step_ms > 0 ? 1e3 / step_ms : 0; }
  double particleStepsPerS() const { return stepsPerS() * double(particles()); }
  double fluidStepsPerS() const { return stepsPerS() * double(fluid); }
  // mean_neighbours is a mean over fluid particles (NeighbourStats).
  double interactionsPerS() const { return fluidStepsPerS() * mean_neighbours; }
};

std::string toJson(const Record& r, const BenchArgs& a, const std::string& backend,
                   const std::string& card, const std::string& kernel, double h_factor,
                   const SceneConfig& base) {
  std::string ms;
  for (const char* s : kStages) {
    if (!ms.empty()) ms += ", ";
    const auto it = r.stage_ms.find(s);
    ms += fmt::format("\"{}\": {}", s, jsonNumber(it == r.stage_ms.end() ? 0.0 : it->second));
  }
  const double n = double(std::max<std::size_t>(r.particles(), 1));
  return fmt::format(
      "  {{\"target\": {}, \"status\": \"{}\", \"backend\": \"{}\", \"card\": \"{}\", "
      "\"kernel\": \"{}\", \"h_factor\": {}, \"block_N\": {}, \"tpp\": {}, \"prune\": \"{}\", \"geometry\": \"{}\", \"column\": [{}, {}, {}], "
      "\"spacing_m\": {}, \"particles\": {}, \"fluid\": {}, \"boundary\": {}, "
      "\"steps\": {}, \"warmup\": {}, \"repeats\": {}, \"ms\": {{{}}}, \"step_ms\": {}, "
      "\"surface_wall_ms\": {}, \"steps_per_s\": {}, \"particle_steps_per_s\": {}, "
      "\"fluid_particle_steps_per_s\": {}, "
      "\"mean_neighbours\": {}, \"mean_candidates\": {}, \"mean_staged\": {}, "
      "\"interactions_per_s\": {}, "
      "\"pieces\": {}, \"mean_particles_per_piece\": {}, \"memory_bytes\": {}, "
      "\"bytes_per_particle\": {}, \"solver\": \"{}\", \"density\": \"{}\", "
      "\"density_diffusion\": \"{}\", \"viscosity_alpha\": {}, "
      "\"pcisph_mean_iterations\": {}, \"pcisph_max_iterations\": {}, "
      "\"pcisph_max_density_error\": {}, \"pcisph_cap_hits\": {}, "
      "\"probe_set\": \"{}\", \"probe_columns\": {}, \"probe_points\": {}, \"probe_terms\": {}, "
      "\"probe_ms\": {}, \"probe_snapshot_ms\": {}, \"probe_bytes_per_sample\": {}, "
      "\"snapshot_bytes\": {}, \"probe_match\": {}}}",
      r.target, jsonEscape(r.status), backend, jsonEscape(card), kernel, jsonNumber(h_factor),
      a.block, a.tpp, a.prune, a.geometry, r.nx, r.nx, r.nz, jsonNumber(r.spacing), r.particles(), r.fluid, r.boundary,
      a.steps, a.warmup, a.repeats, ms, jsonNumber(r.step_ms), jsonNumber(r.surface_wall_ms),
      jsonNumber(r.stepsPerS()), jsonNumber(r.particleStepsPerS()), jsonNumber(r.fluidStepsPerS()),
      jsonNumber(r.mean_neighbours), jsonNumber(r.mean_candidates), jsonNumber(r.mean_staged),
      jsonNumber(r.interactionsPerS()), r.pieces,
      jsonNumber(r.pieces ? double(r.particles()) / double(r.pieces) : 0.0), r.memory,
      jsonNumber(double(r.memory) / n), base.solver, base.density, base.density_diffusion,
      jsonNumber(base.viscosity_alpha),
      jsonNumber(r.pcisph.meanIterations()), r.pcisph.max_iterations_used,
      jsonNumber(r.pcisph.max_density_error), r.pcisph.cap_hits, r.probe_set, r.probe_columns,
      r.probe_points, r.probe_terms, jsonNumber(r.probe_ms), jsonNumber(r.probe_snapshot_ms),
      jsonNumber(r.probe_bytes), 44 * r.particles(), r.probe_match ? "true" : "false");
}

void writeJson(const std::string& path, const std::vector<std::string>& records) {
  if (path.empty()) return;
  std::ofstream out(path);
  if (!out) throw ConfigError(fmt::format("--json: cannot write '{}'", path));
  out << "[\n";
  for (std::size_t i = 0; i < records.size(); ++i)
    out << records[i] << (i + 1 < records.size() ? ",\n" : "\n");
  out << "]\n";
}

bool isOutOfMemory(const std::string& what) {
  return what.find("out of memory") != std::string::npos ||
         what.find("cudaErrorMemoryAllocation") != std::string::npos;
}

// One probe sample per timed step through the backend (after one untimed: the query's upload),
// then a few through a snapshot (download + the host reference), wall clock each, medians.
void timeProbes(Record& r, const SceneConfig& cfg, Simulation& sim, const BenchArgs& a) {
  using Clock = std::chrono::steady_clock;
  Backend& b = sim.backend();
  const ProbeSet set(cfg, sim.scene().phys);
  r.probe_columns = set.columns().size();
  r.probe_points = set.query().points.size();
  const ProbePartial first = set.evaluateLocal(b);
  for (const auto& t : first.terms) r.probe_terms += t.size();
  auto probeBytes = [&] {
    const auto x = b.transferBytes();
    const auto it = x.find("probes");
    return it == x.end() ? 0.0 : double(it->second);
  };
  const double bytes0 = probeBytes();
  std::vector<double> dev, snap;
  std::vector<double> v_dev, v_snap;
  for (int s = 0; s < a.steps; ++s) {
    const auto t0 = Clock::now();
    v_dev = set.evaluate(b);
    dev.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  r.probe_bytes = (probeBytes() - bytes0) / a.steps;
  for (int s = 0; s < std::min(a.steps, 3); ++s) {
    const auto t0 = Clock::now();
    ParticleStore all;
    b.download(all);
    v_snap = set.evaluate(all);
    snap.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  r.probe_ms = median(dev);
  r.probe_snapshot_ms = median(snap);
  r.probe_match = v_dev.size() == v_snap.size() &&
                  (v_dev.empty() ||
                   std::memcmp(v_dev.data(), v_snap.data(), v_dev.size() * sizeof(double)) == 0);
}

void runSize(Record& r, const SceneConfig& cfg, const BenchArgs& a, const std::string& which) {
  Scene scene = buildScene(cfg);
  r.fluid = scene.n_fluid;
  r.boundary = scene.n_boundary;
  auto backend = selectBackend(which, a.block, false, true, a.tpp, a.prune == "on");
  Simulation sim(std::move(scene), std::move(backend), a.block);
  sim.initialise();
  Backend& b = sim.backend();
  for (int s = 0; s < a.warmup; ++s) sim.step();
  b.surfaceParticles();
  const PcisphStats warm_stats = sim.pcisphStats();
  std::map<std::string, std::vector<double>> stage;
  std::vector<double> step_ms, surf_ms;
  using Clock = std::chrono::steady_clock;
  for (int rep = 0; rep < a.repeats; ++rep) {
    b.resetStageTimes();
    double wall_step = 0, wall_surf = 0;
    for (int s = 0; s < a.steps; ++s) {
      const auto t0 = Clock::now();
      sim.step();
      const auto t1 = Clock::now();
      b.surfaceParticles();
      const auto t2 = Clock::now();
      wall_step += std::chrono::duration<double, std::milli>(t1 - t0).count();
      wall_surf += std::chrono::duration<double, std::milli>(t2 - t1).count();
    }
    const auto times = b.stageTimesMs();
    for (const char* st : kStages) {
      const auto it = times.find(st);
      stage[st].push_back(it == times.end() ? 0.0 : it->second / a.steps);
    }
    step_ms.push_back(wall_step / a.steps);
    surf_ms.push_back(wall_surf / a.steps);
  }
  {
    // PCISPH iterations of the timed steps only (the warm-up ones subtracted).
    const PcisphStats& all = sim.pcisphStats();
    r.pcisph = all;
    r.pcisph.steps = all.steps - warm_stats.steps;
    r.pcisph.iterations = all.iterations - warm_stats.iterations;
    r.pcisph.cap_hits = all.cap_hits - warm_stats.cap_hits;
    r.pcisph.retries = all.retries - warm_stats.retries;
  }
  for (const auto& kv : stage) r.stage_ms[kv.first] = median(kv.second);
  r.step_ms = median(step_ms);
  r.surface_wall_ms = median(surf_ms);
  if (r.probe_set != "none") timeProbes(r, cfg, sim, a);
  // Neighbour statistics and B' of the last neighbour structure (rebuilt for the current state).
  b.buildNeighbours();
  const NeighbourStats ns = b.neighbourStats();
  r.mean_neighbours = ns.mean_neighbours;
  r.mean_candidates = ns.mean_candidates;
  r.mean_staged = ns.mean_staged;
  r.pieces = b.blockList().piece_start.size();
  r.memory = b.memoryBytes();
}

#ifdef SPH_HAVE_EGL
// sph bench --render: per size, the dam break after the warm-up steps, then per field
// resolution `frames` timed frames (after 2 untimed): ms per stage (wall clock, each stage waited
// for: extraction = surface particles; field = bounds + distance field + occupancy + hand-over to
// OpenGL; raycast = skip grids + bounds pass + rays + read-back of the RGBA frame), medians, and
// fps = 1000 / (sum of the three). The raycast by part: the GPU time of the skip grids, the
// bounds pass and the rays (GL timestamp queries) and the wall time of the read-back once the GPU
// is done. Then one more, untimed frame counts the rays' samples (atomics in the shader).
int runRenderBench(const BenchArgs& a, const SceneConfig& base, const std::vector<long long>& targets,
                   const std::string& which, const std::string& card) {
  const std::vector<long long> fields = parseSizes(a.field_sizes);
  fmt::print("sph bench --render: {} backend on {}, {}x{}, {} timed frames (median) after {} "
             "physics steps, {}\n", which, card, a.width, a.height, a.frames, a.warmup,
             a.fixed_step ? "fixed step (--fixed-step)" : "empty-space skipping");
  fmt::print("{:>10} {:>8} {:>9} | {:>8} {:>7} {:>8} {:>7} | {:>6} {:>6} {:>7} {:>7} | {:>7} | "
             "{:>7} {:>6} | {}\n", "fluid", "surface", "field", "extract", "field", "raycast",
             "total", "grids", "bounds", "rays", "readbk", "fps", "samples", "steps", "context");
  std::vector<std::string> json;
  int failures = 0;
  for (long long target : targets) {
    long long nx = 0, nz = 0;
    SceneConfig cfg = sizedScene(base, target, nx, nz, a.geometry, a.scene_path);
    cfg.render_width = a.width;
    cfg.render_height = a.height;
    try {
      Scene scene = buildScene(cfg);
      const std::size_t n_fluid = scene.n_fluid;
      auto backend = selectBackend(which, a.block, false, false, a.tpp, a.prune == "on");
      Simulation sim(std::move(scene), std::move(backend), a.block);
      sim.initialise();
      for (int s = 0; s < a.warmup; ++s) sim.step();
      for (long long res : fields) {
        cfg.field_resolution = int(res);
        RenderSettings rs = renderSettings(cfg);
        rs.skip_empty = !a.fixed_step;
        FrameRenderer r(rs, which == "cuda" ? 0 : -1);  // throws: no interop
        std::vector<double> ex, fi, rc, pg, pb, pr, prb;
        std::size_t surf = 0;
        for (int f = 0; f < a.frames + 2; ++f) {
          r.render(sim.backend());
          if (f < 2) continue;
          const FrameTimes& t = r.times();
          ex.push_back(t.extract_ms);
          fi.push_back(t.field_ms);
          rc.push_back(t.raycast_ms);
          pg.push_back(t.parts.skip_grids_ms);
          pb.push_back(t.parts.bounds_ms);
          pr.push_back(t.parts.rays_ms);
          prb.push_back(t.parts.readback_ms);
          surf = t.surface_particles;
        }
        r.countSamples(true);
        r.render(sim.backend());
        const RaySamples rays = r.times().samples;
        // Per ray that took a sample: samples that read the field, and the fixed step's samples.
        const double per = rays.rays ? 1.0 / double(rays.rays) : 0.0;
        const double spr = double(rays.samples) * per, steps = double(rays.steps) * per;
        const double e = median(ex), fm = median(fi), rm = median(rc), tot = e + fm + rm;
        const double grids = median(pg), bounds = median(pb), rays_ms = median(pr);
        const double readback = median(prb);
        const std::string dims = fmt::format("{}x{}x{}", r.times().field_dims[0],
                                             r.times().field_dims[1], r.times().field_dims[2]);
        fmt::print("{:>10} {:>8} {:>9} | {:>8.3f} {:>7.3f} {:>8.3f} {:>7.3f} | {:>6.3f} {:>6.3f} "
                   "{:>7.3f} {:>7.3f} | {:>7.1f} | {:>7.1f} {:>6.1f} | {} ({})\n",
                   n_fluid, surf, dims, e, fm, rm, tot, grids, bounds, rays_ms, readback,
                   1e3 / tot, spr, steps, r.description(),
                   r.gpuPath() ? "CUDA-GL interop" : "CPU field");
        std::fflush(stdout);
        json.push_back(fmt::format(
            "  {{\"target\": {}, \"fluid\": {}, \"surface\": {}, \"field\": \"{}\", "
            "\"width\": {}, \"height\": {}, \"extract_ms\": {}, \"field_ms\": {}, "
            "\"raycast_ms\": {}, \"fps\": {}, \"gpu_skip_grids_ms\": {}, "
            "\"gpu_bounds_ms\": {}, \"gpu_rays_ms\": {}, \"readback_ms\": {}, "
            "\"skipping\": {}, \"rays\": {}, \"samples_per_ray\": {}, "
            "\"steps_per_ray\": {}, \"skips_per_ray\": {}, \"backend\": \"{}\", "
            "\"card\": \"{}\", \"context\": \"{}\", \"interop\": {}}}",
            target, n_fluid, surf, dims, a.width, a.height, jsonNumber(e), jsonNumber(fm),
            jsonNumber(rm), jsonNumber(1e3 / tot), jsonNumber(grids), jsonNumber(bounds),
            jsonNumber(rays_ms), jsonNumber(readback), a.fixed_step ? "false" : "true",
            rays.rays, jsonNumber(spr), jsonNumber(steps), jsonNumber(double(rays.skips) * per),
            which, jsonEscape(card), jsonEscape(r.description()),
            r.gpuPath() ? "true" : "false"));
        writeJson(a.json, json);
      }
    } catch (const std::exception& e) {
      fmt::print("{:>10} (target {} fluid): failed: {}\n", "-", target, e.what());
      ++failures;
    }
  }
  fmt::print("stage columns: wall-clock ms per frame, each stage waited for; raycast by part: GPU "
             "time of the skip grids, the bounds pass and the rays, then the wall time of reading "
             "the {}x{} RGBA frame back; samples: per ray that took one, those that read the "
             "field; steps: the fixed step's samples on the same rays\n", a.width, a.height);
  return failures ? 1 : 0;
}
#endif

}  // namespace

std::function<int()> addBenchCommand(CLI::App& app) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Benchmark the dam break at the paper's particle counts (ms per stage, steps/s)");
  cmd->add_option("--backend", a->backend, "auto | cuda | cpu")
      ->check(CLI::IsMember({"auto", "cuda", "cpu"}))
      ->capture_default_str();
  cmd->add_option("--sizes", a->sizes,
                  "fluid particle counts, comma separated, k/M suffixes allowed (default: "
                  "16128,75200,129024,255600,1M,4M,16M on the GPU, 16128 on the CPU)");
  cmd->add_option("--scene", a->scene, "scene file giving tank, domain and physics (default: "
                                       "configs/dam_break.toml)");
  cmd->add_option("--geometry", a->geometry,
                  "column: the scene's tank with a square fluid column sized to each count (the "
                  "paper's counts; the default without --scene); scene: the scene as written, "
                  "its spacing scaled to each count (the default with --scene)")
      ->check(CLI::IsMember({"column", "scene"}));
  cmd->add_option("--set", a->sets, "scene override section.key=value (repeatable)");
  cmd->add_option("--steps", a->steps, "timed steps per repeat")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  // At least one: the first step after initialise() reuses its sort and density pass (only
  // forces and integration run), so timing it would report a partial step.
  cmd->add_option("--warmup", a->warmup,
                  "untimed steps before timing (at least 1: the first step reuses the set-up's "
                  "sort and density)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--repeats", a->repeats, "repeats; the median is reported")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--kernel", a->kernel, "smoothing kernel: cubic_spline | wendland_c2")
      ->check(CLI::IsMember({"cubic_spline", "wendland_c2"}));
  cmd->add_option("--h-factor,--spacing-factor", a->h_factor,
                  "h = factor x spacing (support radius 2h; default: the scene's)")
      ->check(CLI::Range(0.5, 3.0));
  cmd->add_option("--tpp", a->tpp, "CUDA threads per particle in the pair passes (1, 2, 4, 8)")
      ->check(CLI::IsMember({1, 2, 4, 8}));
  cmd->add_option("--prune", a->prune,
                  "CUDA: stage only the candidates within R of each piece's box (on), or every "
                  "particle of the 27 blocks as the paper does (off); the same sums either way")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_option("--block", a->block, "N: particles per piece (CUDA block = N x tpp threads)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->add_option("--json", a->json, "write one JSON record per size to this file");
  cmd->add_option("--solver", a->solver,
                  "pressure solver: wcsph | pcisph (default: the scene's solver.method)")
      ->check(CLI::IsMember({"wcsph", "pcisph"}));
  cmd->add_option("--viscosity", a->viscosity,
                  "artificial viscosity alpha (physics.viscosity_alpha; 0 compiles the viscosity "
                  "term out of the force loops)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--render", a->render,
                "benchmark rendering (surface extraction, distance field, raycast) instead of the "
                "physics; default sizes 255600,1M on the GPU");
  cmd->add_option("--fields", a->field_sizes, "--render: field resolutions (per axis)")
      ->capture_default_str();
  cmd->add_option("--frames", a->frames, "--render: timed frames per field resolution")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--probes", a->probes,
                  "auto: time one probe sample of the scene's probes (a built-in set like "
                  "configs/validation/lobovsky.toml's when it has none) through the backend and "
                  "through a snapshot; none: no probe timing")
      ->check(CLI::IsMember({"auto", "none"}))
      ->capture_default_str();
  cmd->add_option("--width", a->width, "--render: frame width")->check(CLI::Range(16, 8192));
  cmd->add_option("--height", a->height, "--render: frame height")->check(CLI::Range(16, 8192));
  cmd->add_flag("--fixed-step", a->fixed_step,
                "--render: raycast every sample (no empty-space skipping: the same frame, for "
                "comparison)");

  return [a]() -> int {
    std::string which = a->backend;
    std::string why;
    if (which == "auto") which = cudaDeviceCount(&why) > 0 ? "cuda" : "cpu";
    if (which == "cuda" && cudaDeviceCount(&why) == 0)
      throw ConfigError(fmt::format("--backend cuda: no usable CUDA device ({})", why));
    if (a->render && !renderAvailable())
      throw ConfigError("sph bench --render: " + renderUnavailableReason());
    const std::string sizes =
        !a->sizes.empty()
            ? a->sizes
            : a->render ? (which == "cuda" ? "255600,1M" : "16128")
                        : (which == "cuda" ? "16128,75200,129024,255600,1M,4M,16M" : "16128");
    const std::vector<long long> targets = parseSizes(sizes);
    const std::string path =
        a->scene.empty() ? std::string(SPH_SOURCE_DIR) + "/configs/dam_break.toml" : a->scene;
    std::vector<std::string> sets = a->sets;
    if (!a->kernel.empty()) sets.push_back("sph.kernel=\"" + a->kernel + "\"");
    if (a->h_factor > 0) sets.push_back(fmt::format("sph.h_factor={}", a->h_factor));
    if (!a->solver.empty()) sets.push_back("solver.method=\"" + a->solver + "\"");
    if (a->viscosity >= 0) sets.push_back(fmt::format("physics.viscosity_alpha={}", a->viscosity));
    const SceneConfig base = loadScene(path, sets);
    a->scene_path = path;
    if (a->geometry.empty()) a->geometry = a->scene.empty() ? "column" : "scene";
    const std::string card = which == "cuda" ? cudaDeviceName(0) : cpuName();
#ifdef SPH_HAVE_EGL
    if (a->render) return runRenderBench(*a, base, targets, which, card);
#endif

    fmt::print("sph bench: {} backend on {}\n", which, card);
    fmt::print("scene {} ({}, geometry {}), solver {}, density {}{}, kernel {}, h = {} x "
               "spacing, viscosity alpha {}, N = {}, tpp = {}, pruning {}, {} warm-up + {} timed steps x {} "
               "repeats (median)\n",
               path, base.name, a->geometry, base.solver, base.density,
               base.density_diffusion == "none" ? "" : " + " + base.density_diffusion + " diffusion",
               base.kernel, base.h_factor, base.viscosity_alpha, a->block, a->tpp, a->prune, a->warmup,
               a->steps, a->repeats);
    fmt::print("probes: {}\n", a->probes == "none" ? "not timed (--probes none)"
                                 : hasProbes(base) ? "the scene's"
                                                   : "built-in (Lobovsky's set on the tank: addBenchProbes)");
    const bool pcisph = base.solver == "pcisph";
    if (pcisph)
      fmt::print("PCISPH: density error target {}%, iterations {}..{}; the pcisph column is the "
                 "iteration loop (predict + predicted density + pressure forces; its wall "
                 "pressure passes are in density)\n",
                 100.0 * base.density_error, base.min_iterations, base.max_iterations);
    fmt::print("{:>10} {:>10} {:>9} | {:>9} {:>7} {:>8} {:>9} {:>8} | {:>8} {:>8} {:>9} | "
               "{:>5} {:>6} {:>6} {:>8} | {:>5} | {:>8} {:>8}{}\n",
               "particles", "fluid", "boundary", "keys+sort", "blocks", "density", "forces+int",
               "surface", "step ms", "steps/s", "Mpsteps/s", "nbrs", "cands", "staged", "Ginter/s", "B/p",
               "probe ms", "snap ms",
               pcisph ? fmt::format(" | {:>8} {:>6} {:>7}", "pcisph", "iters", "err %") : "");
    std::vector<std::string> json;
    int failures = 0;
    for (long long target : targets) {
      Record r;
      r.target = target;
      SceneConfig cfg = sizedScene(base, target, r.nx, r.nz, a->geometry, a->scene_path);
      r.spacing = cfg.spacing;
      if (a->probes == "auto") {
        r.probe_set = hasProbes(cfg) ? "scene" : "built-in";
        if (!hasProbes(cfg)) addBenchProbes(cfg);
      }
      try {
        runSize(r, cfg, *a, which);
      } catch (const std::bad_alloc&) {
        r.status = "skipped: out of host memory";
      } catch (const SimulationError& e) {
        r.status = std::string("failed: ") + e.what();
        ++failures;
      } catch (const std::exception& e) {
        if (isOutOfMemory(e.what())) r.status = std::string("skipped: out of memory (") + e.what() + ")";
        else {
          r.status = std::string("failed: ") + e.what();
          ++failures;
        }
      }
      if (r.status == "ok") {
        auto ms = [&](const char* s) { return r.stage_ms.count(s) ? r.stage_ms.at(s) : 0.0; };
        const bool probed = r.probe_set != "none";
        fmt::print("{:>10} {:>10} {:>9} | {:>9.3f} {:>7.3f} {:>8.3f} {:>9.3f} {:>8.3f} | "
                   "{:>8.3f} {:>8.1f} {:>9.1f} | {:>5.1f} {:>6.1f} {:>6.1f} {:>8.2f} | {:>5.1f} | "
                   "{:>8} {:>8}{}\n",
                   r.particles(), r.fluid, r.boundary, ms("keys+sort"), ms("blocks"),
                   ms("density"), ms("forces+integrate"), ms("surface"), r.step_ms,
                   r.stepsPerS(), r.particleStepsPerS() * 1e-6, r.mean_neighbours,
                   r.mean_candidates, r.mean_staged, r.interactionsPerS() * 1e-9,
                   double(r.memory) / double(std::max<std::size_t>(r.particles(), 1)),
                   probed ? fmt::format("{:.3f}", r.probe_ms) : "-",
                   probed ? fmt::format("{:.3f}", r.probe_snapshot_ms) : "-",
                   pcisph ? fmt::format(" | {:>8.3f} {:>6.2f} {:>7.3f}",
                                        ms("pcisph predict") + ms("pcisph density") +
                                            ms("pcisph forces"),
                                        r.pcisph.meanIterations(),
                                        100.0 * r.pcisph.max_density_error)
                          : std::string());
      } else {
        fmt::print("{:>10} (target {} fluid): {}\n", r.particles(), target, r.status);
      }
      std::fflush(stdout);
      json.push_back(toJson(r, *a, which, card, base.kernel, base.h_factor, base));
      writeJson(a->json, json);  // after every size, so a cut-off run keeps what it measured
    }
    fmt::print("stage columns: GPU ms per step from CUDA events (CPU: wall clock); step ms: wall "
               "clock of one physics step (keys+sort .. forces+integrate, without surface); "
               "Mpsteps/s: all particles x steps/s; nbrs: fluid neighbours within R; cands: "
               "the 27 blocks' particles per fluid particle; staged: those a pair pass tests "
               "(CUDA: within R of the piece's box, --prune); Ginter/s: fluid particles x "
               "steps/s x mean neighbours; probe ms: wall clock of one probe sample through the backend (the "
               "GPU copies only the sample's words and terms), snap ms: the same sample through "
               "a full snapshot (download + host evaluation)\n");
    return failures ? 1 : 0;
  };
}

}  // namespace sph::app
