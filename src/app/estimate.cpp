#include "app/estimate.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <regex>
#include <vector>

#include <omp.h>

#include "core/config.h"
#include "core/log.h"
#include "core/scene.h"
#include "io/hdf5_writer.h"

namespace sph::app {

namespace {

// The same lattice rules as scene.cpp (latticeCount, inside); counted, not pushed.
long long latticeCount(double lo, double hi, double dx) {
  return std::max(0LL, (long long)std::floor((hi - lo) / dx + 1e-9));
}

// Indices [first, last) of the lattice points base + (i + 1/2) dx, i in [0, n), that lie in the
// open interval (lo - pad, hi + pad): the points are monotone in i, so it is one interval. The
// test is buildScene's own expression, point by point, so rounding at a face is the same.
struct Range {
  long long first = 0, last = 0;
  long long size() const { return std::max(0LL, last - first); }
};
Range insideRange(double base, long long n, double dx, double lo, double hi, double pad) {
  Range r{n, n};
  for (long long i = 0; i < n; ++i) {
    const double x = base + (i + 0.5) * dx;
    const bool in = x > lo - pad && x < hi + pad;
    if (in && r.first == n) r.first = i;
    if (in) r.last = i + 1;
  }
  if (r.first == n) r = Range{0, 0};
  return r;
}

Range intersect(Range a, Range b) { return Range{std::max(a.first, b.first), std::min(a.last, b.last)}; }

[[noreturn]] void outsideDomain(const SceneConfig& c, const double p[3], const std::string& what) {
  throw ConfigError(fmt::format(
      "{}: {} reach outside the domain (particle at [{:.4g}, {:.4g}, {:.4g}] m, domain "
      "[{}, {}, {}]..[{}, {}, {}] m); enlarge domain.min/domain.max",
      c.name, what, p[0], p[1], p[2], c.domain.min[0], c.domain.min[1], c.domain.min[2],
      c.domain.max[0], c.domain.max[1], c.domain.max[2]));
}

// buildScene checks every particle's float position; the lattice's extreme corners decide it.
void checkCorners(const SceneConfig& c, const double lo[3], const long long n[3], double dx,
                  const std::string& what) {
  if (n[0] == 0 || n[1] == 0 || n[2] == 0) return;
  for (int a = 0; a < 3; ++a) {
    for (long long i : {0LL, n[a] - 1}) {
      double p[3];
      for (int b = 0; b < 3; ++b) p[b] = double(float(lo[b] + 0.5 * dx));
      p[a] = double(float(lo[a] + (i + 0.5) * dx));
      if (p[a] < c.domain.min[a] || p[a] > c.domain.max[a]) outsideDomain(c, p, what);
    }
  }
}

// Points of fluid block b that no obstacle (padded by dx/2) and no earlier block covers:
// inclusion-exclusion over the blockers, each a product of three index ranges.
uint64_t fluidBlockCount(const SceneConfig& cfg, std::size_t b, double dx) {
  const auto& f = cfg.fluids[b].box;
  long long n[3];
  for (int a = 0; a < 3; ++a) n[a] = latticeCount(f.min[a], f.max[a], dx);
  std::vector<std::array<Range, 3>> blockers;
  auto add = [&](const BoxRegion& box, double pad) {
    std::array<Range, 3> r;
    for (int a = 0; a < 3; ++a) r[a] = insideRange(f.min[a], n[a], dx, box.min[a], box.max[a], pad);
    if (r[0].size() && r[1].size() && r[2].size()) blockers.push_back(r);
  };
  for (const auto& o : cfg.obstacles) add(o.box, 0.5 * dx);
  for (std::size_t e = 0; e < b; ++e) add(cfg.fluids[e].box, 0.0);
  if (blockers.size() > 20)
    throw ConfigError(fmt::format("{}: fluid[{}] overlaps {} obstacles and fluid blocks; the "
                                  "estimate handles at most 20",
                                  cfg.name, b, blockers.size()));
  const uint64_t all = uint64_t(n[0]) * uint64_t(n[1]) * uint64_t(n[2]);
  long long covered = 0;  // points in the union of the blockers
  for (uint64_t mask = 1; mask < (uint64_t(1) << blockers.size()); ++mask) {
    std::array<Range, 3> r{Range{0, n[0]}, Range{0, n[1]}, Range{0, n[2]}};
    int bits = 0;
    for (std::size_t k = 0; k < blockers.size(); ++k)
      if (mask >> k & 1) {
        ++bits;
        for (int a = 0; a < 3; ++a) r[a] = intersect(r[a], blockers[k][a]);
      }
    const long long v = r[0].size() * r[1].size() * r[2].size();
    covered += (bits % 2 ? v : -v);
  }
  return all - uint64_t(covered);
}

}  // namespace

ParticleCounts countParticles(const SceneConfig& cfg) {
  ParticleCounts c;
  const double dx = cfg.spacing;
  const double h = cfg.h_factor * dx;
  for (std::size_t b = 0; b < cfg.fluids.size(); ++b) {
    const uint64_t nb = fluidBlockCount(cfg, b, dx);
    c.fluid += nb;
    const auto& f = cfg.fluids[b].box;
    const double lo[3] = {f.min[0], f.min[1], f.min[2]};
    const long long n[3] = {latticeCount(f.min[0], f.max[0], dx), latticeCount(f.min[1], f.max[1], dx),
                            latticeCount(f.min[2], f.max[2], dx)};
    if (nb > 0) checkCorners(cfg, lo, n, dx, "fluid blocks");
  }
  if (!cfg.emitters.empty()) {
    for (const Emitter& e : cfg.emitters) {
      const NozzleLattice L = nozzleLattice(e, dx);
      c.emitted += uint64_t(L.perLayer()) * uint64_t(layersBy(e, L, cfg.end_time));
    }
  }
  if (c.fluid == 0 && cfg.emitters.empty())
    throw ConfigError(fmt::format("{}: the fluid blocks hold no particle at spacing {} m "
                                  "(particles.spacing larger than the blocks?)",
                                  cfg.name, dx));
  const int L_full = int(std::ceil(2.0 * h / dx - 1e-9));
  const long long L = cfg.container_layers > 0 ? cfg.container_layers : L_full;
  if (cfg.has_container) {
    const auto& ct = cfg.container;
    double lo[3];
    long long n[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = ct.min[a] - L * dx;
      n[a] = latticeCount(ct.min[a], ct.max[a], dx) + 2 * L;
    }
    const long long nz_top = cfg.container_open_top ? n[2] - L : n[2];
    const long long inner_z = std::max(0LL, std::min(nz_top, n[2] - L) - L);
    c.wall += uint64_t(n[0] * n[1] * nz_top - (n[0] - 2 * L) * (n[1] - 2 * L) * inner_z);
    const long long nc[3] = {n[0], n[1], nz_top};
    checkCorners(cfg, lo, nc, dx, "container walls (container.min/max with container.layers)");
  }
  for (const auto& o : cfg.obstacles) {
    long long n[3];
    for (int a = 0; a < 3; ++a) n[a] = std::max(1LL, latticeCount(o.box.min[a], o.box.max[a], dx));
    auto inner = [&](int a) { return std::max(0LL, n[a] - 2 * L); };
    c.wall += uint64_t(n[0] * n[1] * n[2] - inner(0) * inner(1) * inner(2));
    const double lo[3] = {o.box.min[0], o.box.min[1], o.box.min[2]};
    checkCorners(cfg, lo, n, dx, "obstacles");
  }
  const std::size_t boxes = cfg.obstacles.size() + (cfg.has_container ? 1 : 0);
  if (boxes > std::size_t(kMaxCollisionBoxes))
    throw ConfigError(fmt::format("{}: at most {} obstacles are supported", cfg.name,
                                  kMaxCollisionBoxes - (cfg.has_container ? 1 : 0)));
  return c;
}

// One rank, CPU backend, at the peak (the step-0 output and diagnostics, while the backend holds
// its copy): what the run keeps, by array, in bytes per particle.
//   Scene::particles (kept by the Simulation)             44   11 arrays x 4 B
//   backend copy of the store                              44
//   backend accelerations (3 floats) + Morton keys         16
//   snapshot for the step file / diagnostics               44
//   writer and diagnostics buffers (index lists, packed
//   positions, int64 ids, sort keys) and allocator slack   32
// Measured (peak RSS, dam break at 18k-393k particles, tests/cli/estimate.sh): 179 B per particle
// above a base of 27 MiB, the base within 2 MiB of processResidentBytes().
double hostBytesPerParticle(const SceneConfig& cfg, bool cuda, int ranks) {
  const bool pcisph = cfg.solver == "pcisph";
  double b = 44 + 44 + 16 + 44 + 32;
  if (pcisph && !cuda) b += 24;  // predicted positions and non-pressure accelerations
  if (cfg.density == "continuity" && !cuda) b += 4;  // the densities of before the fluid pass
  if (cuda) b = 44 + 44 + 32 + 60;  // store, snapshot, buffers, pinned staging (x1.5 growth)
  (void)ranks;  // a rank's owned + ghost particles cost what one rank's particles cost
  return b;
}

double deviceBytesPerParticle(const SceneConfig& cfg) {
  // cuda_backend.cpp: 104 B with every buffer doubled; PCISPH two float4 more. The CUB temporary
  // storage is reused between the sort and the block list and measured at ~0.1 B per particle
  // (sph bench: 104.1 B per particle at 16k-16M).
  return 104.0 + (cfg.solver == "pcisph" ? 32.0 : 0.0) + 0.2;
}

RunEstimate estimateRun(const SceneConfig& cfg, int ranks, bool cuda) {
  RunEstimate e;
  e.counts = countParticles(cfg);
  e.ranks = std::max(ranks, 1);
  e.cuda = cuda;
  const double n = double(e.counts.total());
  const double dx = cfg.spacing;
  e.h = cfg.h_factor * dx;
  if (e.ranks > 1) {
    // Z-order key ranges: each rank borders about two others across a surface of ~N^(2/3)
    // particles, jagged (x1.5), and imports whole neighbour blocks one support radius (R = 2h)
    // or more wide. A rough figure; the largest rank is taken 10% above the mean (the rebalance
    // threshold's default).
    const double per = n / e.ranks;
    const double layers = std::ceil(2.0 * e.h / dx);
    e.ghosts_per_rank = uint64_t(std::min(n - per, 2.0 * 1.5 * std::pow(n, 2.0 / 3.0) * layers));
    e.particles_per_rank = uint64_t(std::ceil(per * (1.0 + cfg.rebalance_threshold))) + e.ghosts_per_rank;
  } else {
    e.particles_per_rank = e.counts.total();
  }
  e.host_base_bytes = processResidentBytes();
  e.host_particle_bytes = uint64_t(hostBytesPerParticle(cfg, cuda, e.ranks) * double(e.particles_per_rank));
  // Rank 0 gathers the global state for output and checkpoints (a ParticleStore, 44 B a particle).
  // Measured at 2 ranks (dam break, 77k and 393k particles): rank 0's peak within 3% of this.
  if (e.ranks > 1) e.host_particle_bytes += uint64_t(44.0 * n);
  e.device_bytes = cuda ? uint64_t(deviceBytesPerParticle(cfg) * double(e.particles_per_rank)) : 0;

  // Time step (solver.cpp): acoustic CFL and the force criterion at gravity, at most dt_max.
  const double g = std::sqrt(cfg.gravity[0] * cfg.gravity[0] + cfg.gravity[1] * cfg.gravity[1] +
                             cfg.gravity[2] * cfg.gravity[2]);
  double height = 0, v0 = 0;
  for (const auto& f : cfg.fluids) {
    height = std::max(height, f.box.max[2] - f.box.min[2]);
    v0 = std::max(v0, std::sqrt(f.velocity[0] * f.velocity[0] + f.velocity[1] * f.velocity[1] +
                                f.velocity[2] * f.velocity[2]));
  }
  double v_jet = v0;  // as buildScene: the jets' speed plus their fall
  if (!cfg.emitters.empty()) {
    for (const Emitter& em : cfg.emitters)
      v_jet = std::max(v_jet, emitterMaxSpeed(cfg, em, nozzleLattice(em, dx)));
  }
  e.max_speed = cfg.max_speed > 0 ? cfg.max_speed : std::max(std::sqrt(2.0 * g * height), v_jet);
  if (e.max_speed <= 0) e.max_speed = 1.0;
  e.c0 = cfg.sound_speed_factor * e.max_speed;
  const double hf = double(float(e.h));
  auto dtAt = [&](double v) {
    double dt;
    if (cfg.solver == "pcisph") dt = v > 0 ? cfg.cfl * hf / v : cfg.dt_max;
    else dt = cfg.cfl * hf / (double(float(e.c0)) + v);
    if (g > 0) dt = std::min(dt, 0.25 * std::sqrt(hf / g));
    return std::min(dt, cfg.dt_max);
  };
  e.first_dt = dtAt(v0);
  e.dt_at_max_speed = dtAt(std::max(v0, e.max_speed));
  auto steps = [&](double dt) {
    uint64_t s = uint64_t(std::ceil(cfg.end_time / dt - 1e-9));
    if (cfg.max_steps > 0) s = std::min<uint64_t>(s, uint64_t(cfg.max_steps));
    return s;
  };
  e.steps_min = steps(e.first_dt);
  e.steps_max = steps(e.dt_at_max_speed);
  return e;
}

uint64_t processResidentBytes() {
  // What every run starts before its first particle: MPI is up (main), OpenMP's thread team and
  // the HDF5 library are started here, so the resident set is the run's base.
  int threads = 0;
#pragma omp parallel
  {
#pragma omp atomic
    threads += 1;
  }
  (void)threads;
  (void)hdf5Description();
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return uint64_t(std::atoll(line.c_str() + 6)) * 1024;
  return 0;
}

uint64_t hostAvailableBytes() {
  uint64_t avail = 0;
  std::ifstream f("/proc/meminfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("MemAvailable:", 0) == 0) avail = uint64_t(std::atoll(line.c_str() + 13)) * 1024;
  // A cgroup v2 limit (a Slurm job's --mem) below what the node has free.
  for (const char* p : {"/sys/fs/cgroup/memory.max"}) {
    std::ifstream g(p);
    std::string v;
    if (g >> v && v != "max") {
      const uint64_t lim = uint64_t(std::atoll(v.c_str()));
      if (lim > 0 && (avail == 0 || lim < avail)) avail = lim;
    }
  }
  return avail;
}

namespace {
std::string gib(uint64_t b) { return fmt::format("{:.3f} GiB", double(b) / double(1ull << 30)); }
std::string mib(uint64_t b) { return fmt::format("{:.1f} MiB", double(b) / double(1ull << 20)); }
}  // namespace

void checkRunFits(const RunEstimate& e, const MemoryLimits& lim, const std::string& scene) {
  const uint64_t total = e.counts.total();
  if (total > uint64_t(std::numeric_limits<uint32_t>::max()))
    throw ConfigError(fmt::format(
        "{}: {} particles ({} fluid + {} wall + {} emitted) exceed the 32-bit particle id range "
        "({}); use a coarser particles.spacing",
        scene, total, e.counts.fluid, e.counts.wall, e.counts.emitted,
        std::numeric_limits<uint32_t>::max()));
  if (e.cuda && e.particles_per_rank >= (uint64_t(1) << 31))
    throw ConfigError(fmt::format(
        "{}: {} particles per rank on one device; the CUDA backend takes at most 2^31 - 1 (32-bit "
        "sorted indices); use more ranks or a coarser particles.spacing",
        scene, e.particles_per_rank));
  const uint64_t host_node = e.host_bytes() * uint64_t(std::max(lim.ranks_per_node, 1));
  if (lim.host_available > 0 && host_node > lim.host_available)
    throw ConfigError(fmt::format(
        "{}: the run needs about {} of host memory per rank ({} ranks on this node: {}), but {} "
        "are available; use more nodes, fewer ranks per node or a coarser particles.spacing",
        scene, gib(e.host_bytes()), lim.ranks_per_node, gib(host_node), gib(lim.host_available)));
  if (lim.device_free > 0 && e.device_bytes > lim.device_free)
    throw ConfigError(fmt::format(
        "{}: the run needs about {} of device memory per rank ({} particles x {:.1f} B), but the "
        "device has {} free; use more ranks (GPUs) or a coarser particles.spacing",
        scene, gib(e.device_bytes), e.particles_per_rank,
        double(e.device_bytes) / double(std::max<uint64_t>(e.particles_per_rank, 1)),
        gib(lim.device_free)));
}

bool estimateWallSeconds(const std::string& path, const RunEstimate& e, const std::string& solver,
                         double* smin, double* smax, std::string* basis, std::string* why) {
  std::ifstream f(path);
  if (!f) {
    *why = fmt::format("--bench: cannot read '{}'", path);
    return false;
  }
  const std::string backend = e.cuda ? "cuda" : "cpu";
  // sph bench --json writes one record per line: pick the numbers and strings by key.
  auto str = [](const std::string& rec, const std::string& key) {
    std::smatch m;
    std::regex re("\"" + key + "\": \"([^\"]*)\"");
    return std::regex_search(rec, m, re) ? m[1].str() : std::string();
  };
  auto num = [](const std::string& rec, const std::string& key) {
    std::smatch m;
    std::regex re("\"" + key + "\": ([-0-9.eE+]+)");
    return std::regex_search(rec, m, re) ? std::atof(m[1].str().c_str()) : 0.0;
  };
  std::vector<std::pair<double, double>> pts;  // (particles, particle-steps/s)
  std::string card;
  std::string line;
  int records = 0;
  while (std::getline(f, line)) {
    if (line.find("\"particle_steps_per_s\"") == std::string::npos) continue;
    ++records;
    if (str(line, "backend") != backend || str(line, "status") != "ok") continue;
    const std::string s = str(line, "solver");
    if (!s.empty() && s != solver) continue;
    const double n = num(line, "particles"), rate = num(line, "particle_steps_per_s");
    if (n > 0 && rate > 0) pts.emplace_back(n, rate);
    card = str(line, "card");
  }
  if (pts.empty()) {
    *why = fmt::format("--bench '{}': {} records, none with status ok for backend {} and solver {}",
                       path, records, backend, solver);
    return false;
  }
  std::sort(pts.begin(), pts.end());
  const double n = double(e.particles_per_rank);
  double rate = pts.front().second;
  if (n >= pts.back().first) rate = pts.back().second;
  else
    for (std::size_t i = 1; i < pts.size(); ++i)
      if (n <= pts[i].first) {
        const double t = pts[i].first > pts[i - 1].first
                             ? std::log(n / pts[i - 1].first) / std::log(pts[i].first / pts[i - 1].first)
                             : 0.0;
        rate = std::exp(std::log(pts[i - 1].second) + std::max(0.0, t) *
                        (std::log(pts[i].second) - std::log(pts[i - 1].second)));
        break;
      }
  if (n < pts.front().first) rate = pts.front().second;
  *smin = double(e.steps_min) * n / rate;
  *smax = double(e.steps_max) * n / rate;
  *basis = fmt::format("{:.3g} particle-steps/s from {} ({} record(s), backend {}{}){}", rate, path,
                       pts.size(), backend, card.empty() ? "" : ", " + card,
                       e.ranks > 1 ? "; per rank, communication not included" : "");
  return true;
}

std::string estimateText(const SceneConfig& cfg, const RunEstimate& e, const MemoryLimits& lim) {
  std::string t;
  if (e.counts.emitted > 0 || !cfg.emitters.empty())
    t += fmt::format("particles: {} fluid + {} wall + {} emitted by time.end = {} at most "
                     "(spacing {} m, h = {:.4g} m)\n",
                     e.counts.fluid, e.counts.wall, e.counts.emitted, e.counts.total(), cfg.spacing,
                     e.h);
  else
    t += fmt::format("particles: {} fluid + {} wall = {} (spacing {} m, h = {:.4g} m)\n",
                     e.counts.fluid, e.counts.wall, e.counts.total(), cfg.spacing, e.h);
  if (e.ranks > 1)
    t += fmt::format("ranks: {}; largest rank about {} particles ({} of them ghosts, estimated)\n",
                     e.ranks, e.particles_per_rank, e.ghosts_per_rank);
  t += fmt::format("host memory per rank: {} ({} base process + {} particle arrays, {:.0f} B per "
                   "particle{})\n",
                   mib(e.host_bytes()), mib(e.host_base_bytes), mib(e.host_particle_bytes),
                   hostBytesPerParticle(cfg, e.cuda, e.ranks),
                   e.ranks > 1 ? "; rank 0 also gathers the global state for output" : "");
  if (e.cuda)
    t += fmt::format("device memory per rank: {} ({:.1f} B per particle, CUDA backend)\n",
                     mib(e.device_bytes), deviceBytesPerParticle(cfg));
  else
    t += "device memory: none (CPU backend)\n";
  if (lim.host_available > 0)
    t += fmt::format("host memory available: {} for {} rank(s) on this node\n", mib(lim.host_available),
                     lim.ranks_per_node);
  if (lim.device_free > 0) t += fmt::format("device memory free: {}\n", mib(lim.device_free));
  t += fmt::format("time step: first dt = {:.4g} s ({}), {:.4g} s once the fluid moves at {:.3g} m/s; "
                   "c0 = {:.4g} m/s\n",
                   e.first_dt, cfg.solver, e.dt_at_max_speed, e.max_speed, e.c0);
  t += fmt::format("steps to time.end = {} s: {} to {}{}\n", cfg.end_time, e.steps_min, e.steps_max,
                   cfg.max_steps > 0 ? fmt::format(" (time.max_steps = {})", cfg.max_steps) : "");
  return t;
}

int printEstimate(const SceneConfig& cfg, const std::string& scene, int ranks, int ranks_per_node,
                  bool cuda, double device_free_gib, const std::string& bench) {
  MemoryLimits lim;
  lim.ranks_per_node = ranks_per_node > 0 ? std::min(ranks_per_node, ranks) : ranks;
  lim.host_available = hostAvailableBytes();
  lim.device_free = uint64_t(std::max(device_free_gib, 0.0) * double(1ull << 30));
  RunEstimate e;
  try {
    e = estimateRun(cfg, ranks, cuda);
  } catch (const ConfigError& err) {
    logError(err.what());
    return 2;
  }
  std::string text = estimateText(cfg, e, lim);
  if (!bench.empty()) {
    double lo = 0, hi = 0;
    std::string basis, why;
    if (!estimateWallSeconds(bench, e, cfg.solver, &lo, &hi, &basis, &why)) {
      logError(why);
      return 2;
    }
    text += fmt::format("wall time: {:.3g} to {:.3g} s ({})\n", lo, hi, basis);
  } else {
    text += "wall time: no bench figures (give --bench FILE from `sph bench --json FILE` on this "
            "machine)\n";
  }
  std::fputs(text.c_str(), stdout);
  try {
    checkRunFits(e, lim, scene);
  } catch (const ConfigError& err) {
    logError(err.what());
    return 2;
  }
  return 0;
}

}  // namespace sph::app
