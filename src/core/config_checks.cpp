// Scene files, the last stage of reading (config.cpp): checks across keys.
#define TOML_HEADER_ONLY 1
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "collision.cuh"
#include "core/config_context.h"
#include "core/emitters.h"
#include "core/scene.h"
#include "core/schema.h"
#include "core/wall_sensor.h"

namespace sph::config_detail {

namespace {

void checkBox(const Context& cx, const std::string& prefix, const BoxRegion& b) {
  static const char* axes[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (!(b.min[a] < b.max[a]))
      cx.fail(
          prefix + ".max",
          fmt::format("{}.min must be less than {}.max on every axis, but on axis {} "
                      "min = {} m >= max = {} m (min {}, max {})",
                      prefix, prefix, axes[a], b.min[a], b.max[a], vecText(b.min), vecText(b.max)));
  }
}

// Options that exist only for WCSPH with the summation density (sph.wall_density =
// "extrapolated", sph.shifting = "fickian"): the error names the key, its value, why the other
// solver or density cannot take it, and the value that turns it off.
void requireWcsphSummation(const Context& cx, const SceneConfig& c, const char* key,
                           const std::string& value, const char* off, const char* why_pcisph,
                           const char* why_continuity) {
  if (c.solver == "pcisph")
    cx.fail(key, fmt::format("{} = {} is a WCSPH option ({}); use solver.method = \"wcsph\" or "
                             "{} = \"{}\"",
                             key, schema::quoteString(value), why_pcisph, key, off));
  else if (c.density != "summation")
    cx.fail(key, fmt::format("{} = {} needs sph.density = \"summation\" ({}); with "
                             "sph.density = {} use {} = \"{}\"",
                             key, schema::quoteString(value), why_continuity,
                             schema::quoteString(c.density), key, off));
}

// [catalyst]: at least one script, each a file that can be read (a missing script would
// otherwise be found by ParaView only after the run has started, on every rank).
void checkCatalyst(const Context& cx, const SceneConfig& c) {
  if (c.catalyst_scripts.empty())
    cx.fail("catalyst.scripts", "the list is empty: name at least one Catalyst Python script "
                                "(e.g. configs/catalyst/pressure_png.py), or remove [catalyst]");
  for (std::size_t i = 0; i < c.catalyst_scripts.size(); ++i) {
    const std::string& f = c.catalyst_scripts[i];
    const std::string key = fmt::format("catalyst.scripts[{}]", i);
    std::error_code ec;
    if (std::filesystem::is_directory(f, ec))
      cx.fail(key, fmt::format("'{}' is a folder, not a Catalyst Python script", f));
    std::FILE* fp = std::fopen(f.c_str(), "rb");
    if (!fp)
      cx.fail(key, fmt::format("cannot open Catalyst script '{}': {}{}", f, std::strerror(errno),
                               std::filesystem::path(f).is_relative()
                                   ? " (a relative path is taken from the working folder)"
                                   : ""));
    std::fclose(fp);
  }
}

// Probe and gauge names become CSV column names: plain identifiers, unique; the front direction
// must be a direction.
void checkProbes(const Context& cx, const SceneConfig& c) {
  std::vector<std::pair<std::string, std::string>> names;  // (name, key)
  for (std::size_t i = 0; i < c.probes.size(); ++i)
    names.emplace_back(c.probes[i].name, fmt::format("probe[{}].name", i));
  for (std::size_t i = 0; i < c.gauges.size(); ++i)
    names.emplace_back(c.gauges[i].name, fmt::format("gauge[{}].name", i));
  std::map<std::string, std::string> seen;  // name -> key (unique in O(n log n))
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i].first;
    const bool ok = !n.empty() && std::all_of(n.begin(), n.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
    });
    if (!ok)
      cx.fail(names[i].second, fmt::format("name {} must be non-empty and use only letters, "
                                           "digits and '_' (it becomes a CSV column name)",
                                           schema::quoteString(n)));
    const auto [it, fresh] = seen.emplace(n, names[i].second);
    if (!fresh)
      cx.fail(names[i].second, fmt::format("name {} is already used by {}", schema::quoteString(n),
                                           it->second));
  }
  // A sensor with an area is a disc on a wall face (core/wall_sensor.h).
  for (std::size_t i = 0; i < c.probes.size(); ++i) {
    const PointProbe& p = c.probes[i];
    if (!(p.diameter > 0)) continue;
    const std::string key = fmt::format("probe[{}].diameter", i);
    if (p.quantity != "pressure")
      cx.fail(key, fmt::format("a sensor area (diameter = {} m) averages the wall pressure; "
                               "probe[{}].quantity is {} (use \"pressure\", or diameter = 0)",
                               p.diameter, i, schema::quoteString(p.quantity)));
    if (wallFaceAxis(c, p.position, 0.5 * c.spacing) < 0)
      cx.fail(key, fmt::format("a sensor disc (diameter = {} m) lies on a wall face, but "
                               "probe[{}].position = {} is not within half a spacing ({} m) of "
                               "an inner face of the container or a face of an obstacle",
                               p.diameter, i, vecText(p.position), 0.5 * c.spacing));
  }
  const Vec3d& d = c.front_direction;
  if (c.surge_front && !(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1e-24))
    cx.fail("probes.front_direction",
            fmt::format("the front direction {} has zero length", vecText(d)));
}

// Overlap of two boxes with a positive volume beyond `tol` on every axis.
bool boxesOverlap(const Vec3d& a_lo, const Vec3d& a_hi, const Vec3d& b_lo, const Vec3d& b_hi,
                  double tol) {
  for (int a = 0; a < 3; ++a)
    if (!(std::min(a_hi[a], b_hi[a]) - std::max(a_lo[a], b_lo[a]) > tol)) return false;
  return true;
}

// Fluid must start in the water, not behind a wall: a fluid box that reaches into the
// container's wall layers (outside its inner faces; the lid only when the top is closed) or lies
// wholly inside an obstacle is an error naming both boxes. (A fluid box that only partly covers
// an obstacle is fine: the obstacle's inside is left out, so water fills around it.)
void checkFluidPlacement(const Context& cx, const SceneConfig& c) {
  static const char* axes[] = {"x", "y", "z"};
  const double dx = c.spacing;
  const double tol = 1e-6 * dx;
  const double h = c.h_factor * dx;  // the wall thickness as buildScene computes it
  const int layers = c.container_layers > 0 ? c.container_layers : int(std::ceil(2.0 * h / dx - 1e-9));
  for (std::size_t i = 0; i < c.fluids.size(); ++i) {
    const BoxRegion& f = c.fluids[i].box;
    const std::string p = fmt::format("fluid[{}]", i);
    if (c.has_container) {
      const BoxRegion& in = c.container;
      Vec3d lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] = in.min[a] - layers * dx;
        hi[a] = in.max[a] + (a == 2 && c.container_open_top ? 0.0 : layers * dx);
      }
      if (boxesOverlap(f.min, f.max, lo, hi, tol)) {
        // The part of the fluid box inside the walls' outer box must lie within the inner faces.
        for (int a = 0; a < 3; ++a) {
          const double g_lo = std::max(f.min[a], lo[a]), g_hi = std::min(f.max[a], hi[a]);
          const bool below = g_lo < in.min[a] - tol, above = g_hi > in.max[a] + tol;
          if (!below && !above) continue;
          const char* face = below ? "min" : "max";
          cx.fail(fmt::format("{}.{}", p, face),
                  fmt::format("fluid box {} reaches into the container's walls: on axis {}, {}.{} "
                              "= {} m is {} container.{} = {} m, where {} wall layer(s) of "
                              "{} m sit; fluid there would start behind the wall. Keep the fluid "
                              "boxes within container.min..container.max",
                              p, axes[a], p, face, below ? f.min[a] : f.max[a],
                              below ? "below" : "above", face, below ? in.min[a] : in.max[a],
                              layers, dx));
        }
      }
    }
    for (std::size_t j = 0; j < c.obstacles.size(); ++j) {
      const BoxRegion& o = c.obstacles[j].box;
      bool inside = true;  // every lattice point of the fluid box is left out (0.5 dx pad)
      for (int a = 0; a < 3; ++a)
        inside &= f.min[a] >= o.min[a] - 0.5 * dx - tol && f.max[a] <= o.max[a] + 0.5 * dx + tol;
      if (inside)
        cx.fail(p + ".min",
                fmt::format("fluid box {} {}..{} lies inside obstacle[{}] {}..{}: it would hold "
                            "no particle (an obstacle's inside is solid); move or remove one of "
                            "them",
                            p, vecText(f.min), vecText(f.max), j, vecText(o.min), vecText(o.max)));
    }
  }
}

// [[emitter]]: one nozzle shape, one of speed and volume flow rate, a direction, a stop after
// the start, and a nozzle whose lattice points lie in the domain and in the water's space (not
// behind the container's walls or inside an obstacle).
void checkEmitters(const Context& cx, const SceneConfig& c) {
  if (c.fluids.empty() && c.emitters.empty())
    cx.fail("fluid", "at least one [[fluid]] box or one [[emitter]] is required (the scene has "
                     "no water)");
  const double dx = c.spacing;
  const int layers = c.container_layers > 0 ? c.container_layers
                                            : int(std::ceil(2.0 * c.h_factor - 1e-9));
  std::uint64_t points = 0;  // lattice points per layer of the nozzles so far (bounded)
  for (std::size_t i = 0; i < c.emitters.size(); ++i) {
    const Emitter& e = c.emitters[i];
    const std::string p = fmt::format("emitter[{}]", i);
    const Vec3d& d = e.direction;
    if (!(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1e-24))
      cx.fail(p + ".direction", fmt::format("the jet direction {} has zero length", vecText(d)));
    const bool rect = e.width > 0 || e.height > 0;
    if (e.radius > 0 && rect)
      cx.fail(p + ".radius",
              fmt::format("give either {0}.radius (a circular nozzle) or {0}.width and {0}.height "
                          "(a rectangular one), not both (radius = {1} m, width = {2} m, height = "
                          "{3} m)",
                          p, e.radius, e.width, e.height));
    if (!(e.radius > 0) && !rect)
      cx.fail(p + ".radius", fmt::format("the nozzle has no size: give {0}.radius, or {0}.width "
                                         "and {0}.height (m)", p));
    if (rect && !(e.width > 0 && e.height > 0))
      cx.fail(p + (e.width > 0 ? ".height" : ".width"),
              fmt::format("a rectangular nozzle needs both {0}.width and {0}.height > 0 (width = "
                          "{1} m, height = {2} m)",
                          p, e.width, e.height));
    if ((e.speed > 0) == (e.volume_flow_rate > 0))
      cx.fail(p + ".speed",
              fmt::format("give exactly one of {0}.speed (m/s) and {0}.volume_flow_rate (m^3/s), "
                          "> 0 (speed = {1}, volume_flow_rate = {2})",
                          p, e.speed, e.volume_flow_rate));
    if (e.stop > 0 && !(e.stop > e.start))
      cx.fail(p + ".stop", fmt::format("stop = {} s must be after start = {} s (or 0: never)",
                                       e.stop, e.start));
    const std::uint64_t bound = nozzlePointBound(e, dx);
    points += bound;
    if (points > kMaxNozzleParticles)
      cx.fail(p + (e.radius > 0 ? ".radius" : ".width"),
              fmt::format("the nozzle{} hold{} about {} lattice points at spacing {} m per layer, "
                          "more than the limit of {} for all emitters",
                          i > 0 ? "s up to this one" : "", i > 0 ? "" : "s", points, dx,
                          kMaxNozzleParticles));
    const NozzleLattice L = nozzleLattice(e, dx);
    if (L.offsets.empty())
      cx.fail(p + (e.radius > 0 ? ".radius" : ".width"),
              fmt::format("the nozzle holds no lattice point at spacing {} m (radius {} m, width "
                          "{} m, height {} m): make it at least one spacing across",
                          dx, e.radius, e.width, e.height));
    for (std::size_t j = 0; j < L.perLayer(); ++j) {
      const Vec3d x = L.point(e, j);
      for (int a = 0; a < 3; ++a)
        if (!(x[a] >= c.domain.min[a] && x[a] <= c.domain.max[a]))
          cx.fail(p + ".position",
                  fmt::format("the nozzle reaches outside the domain: its point {} m lies outside "
                              "domain {}..{} m on axis {}",
                              vecText(x), vecText(c.domain.min), vecText(c.domain.max), "xyz"[a]));
    }
    for (std::size_t j = 0; j < L.perLayer(); ++j) {
      const Vec3d x = L.point(e, j);
      if (c.has_container) {
        const BoxRegion& in = c.container;
        bool in_outer = true, in_inner = true;
        for (int a = 0; a < 3; ++a) {
          const double lo = in.min[a] - layers * dx;
          const double hi = in.max[a] + (a == 2 && c.container_open_top ? 1e300 : layers * dx);
          in_outer &= x[a] > lo && x[a] < hi;
          in_inner &= x[a] > in.min[a] && (x[a] < in.max[a] || (a == 2 && c.container_open_top));
        }
        // Without a releasing open top (CollisionBox::release) the container's faces hold every
        // fluid particle inside: a nozzle outside would have its particles pulled in.
        const bool release = c.container_open_top && c.outflow == "remove";
        if (!release && !in_outer && !in_inner)
          cx.fail(p + ".position",
                  fmt::format("the nozzle point {} m lies outside the container (inner faces "
                              "{}..{} m), whose faces hold every fluid particle inside: place the "
                              "nozzle in or above the container, or let fluid leave it with "
                              "container.open_top = true and domain.outflow = \"remove\"",
                              vecText(x), vecText(in.min), vecText(in.max)));
        if (in_outer && !in_inner)
          cx.fail(p + ".position",
                  fmt::format("the nozzle point {} m lies in the container's walls (inner faces "
                              "{}..{} m, {} layer(s) of {} m): new particles would start behind "
                              "the wall",
                              vecText(x), vecText(in.min), vecText(in.max), layers, dx));
      }
      for (std::size_t o = 0; o < c.obstacles.size(); ++o) {
        const BoxRegion& b = c.obstacles[o].box;
        bool inside = true;
        for (int a = 0; a < 3; ++a)
          inside &= x[a] > b.min[a] - 0.5 * dx && x[a] < b.max[a] + 0.5 * dx;
        if (inside)
          cx.fail(p + ".position",
                  fmt::format("the nozzle point {} m lies inside obstacle[{}] {}..{} m", vecText(x),
                              o, vecText(b.min), vecText(b.max)));
      }
    }
  }
}

}  // namespace

void crossChecks(const Context& cx, const SceneConfig& c) {
  if (const std::string why = sceneNameProblem(c.name); !why.empty())
    cx.fail("scene.name", fmt::format("name {} {}", schema::quoteString(c.name), why));
  static const char* axes[] = {"x", "y", "z"};
  checkBox(cx, "domain", c.domain);
  for (std::size_t i = 0; i < c.fluids.size(); ++i) {
    const std::string p = fmt::format("fluid[{}]", i);
    const BoxRegion& b = c.fluids[i].box;
    checkBox(cx, p, b);
    for (int a = 0; a < 3; ++a) {
      if (b.min[a] < c.domain.min[a])
        cx.fail(p + ".min", fmt::format("fluid box lies outside the domain: on axis {}, {}.min = "
                                        "{} m < domain.min = {} m",
                                        axes[a], p, b.min[a], c.domain.min[a]));
      if (b.max[a] > c.domain.max[a])
        cx.fail(p + ".max", fmt::format("fluid box lies outside the domain: on axis {}, {}.max = "
                                        "{} m > domain.max = {} m",
                                        axes[a], p, b.max[a], c.domain.max[a]));
    }
  }
  // Density diffusion is a term of the continuity equation (kernels/density_rate.cuh), which
  // PCISPH (a summation density at the predicted positions) does not use.
  if (c.density_diffusion != "none" && c.density != "continuity")
    cx.fail("sph.density_diffusion",
            fmt::format("sph.density_diffusion = {} is a term of the continuity equation; set "
                        "sph.density = \"continuity\" too (with sph.density = {} the density is "
                        "summed from the positions every step and has no rate to diffuse)",
                        schema::quoteString(c.density_diffusion), schema::quoteString(c.density)));
  if (c.density == "continuity" && c.solver == "pcisph")
    cx.fail("sph.density", "sph.density = \"continuity\" is a WCSPH option: PCISPH corrects the "
                           "summation density at the predicted positions; use solver.method = "
                           "\"wcsph\" or sph.density = \"summation\"");
  // The extrapolated wall density is a form of the summation density of WCSPH
  // (kernels/pair_terms.cuh, extrapolatedWallDensity); PCISPH's predicted density and the
  // continuity rate count the walls at rest.
  if (c.wall_density == "extrapolated")
    requireWcsphSummation(cx, c, "sph.wall_density", c.wall_density, "rest",
                          "PCISPH keeps its walls at the rest density",
                          "it is a form of the summed density; with a continuity density the "
                          "walls enter the rate at rest");
  // Shifting is applied in the WCSPH integration (kernels/shifting.cuh); PCISPH's loop moves
  // the particles by its predictor, and a continuity density would need the shift's correction
  // term (the summed density is recomputed from the shifted positions).
  if (c.shifting == "fickian")
    requireWcsphSummation(cx, c, "sph.shifting", c.shifting, "none",
                          "PCISPH moves its particles by its own predictor",
                          "a density carried by the continuity equation would have to be "
                          "corrected for each shift");
  if (c.min_iterations > c.max_iterations)
    cx.fail("solver.min_iterations",
            fmt::format("solver.min_iterations = {} exceeds solver.max_iterations = {}",
                        c.min_iterations, c.max_iterations));
  if (c.has_container) checkBox(cx, "container", c.container);
  if (!(c.render_iso < c.render_radius))
    cx.fail("render.iso", fmt::format("iso {} must be smaller than render.radius {} (in units "
                                      "of spacing): the surface must lie inside the band",
                                      c.render_iso, c.render_radius));
  {
    const Vec3d d{c.camera_target[0] - c.camera_position[0],
                  c.camera_target[1] - c.camera_position[1],
                  c.camera_target[2] - c.camera_position[2]};
    const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const Vec3d& u = c.camera_up;
    const Vec3d x{d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0]};
    if (!(dd > 0))
      cx.fail("render.camera_target", "camera_target equals camera_position");
    if (!(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > 1e-12 * dd))
      cx.fail("render.camera_up", fmt::format("camera_up {} is parallel to the view direction",
                                              vecText(u)));
    const Vec3d& l = c.light_direction;
    if (!(l[0] * l[0] + l[1] * l[1] + l[2] * l[2] > 0))
      cx.fail("render.light_direction", "light_direction must not be zero");
  }
  if (c.environment != "sky") {
    std::FILE* f = std::fopen(c.environment.c_str(), "rb");
    if (!f)
      cx.fail("render.environment",
              fmt::format("cannot open environment image '{}': {} (use \"sky\" for the "
                          "procedural sky)", c.environment, std::strerror(errno)));
    std::fclose(f);
  }
  if (c.render_depth_compositing != "auto" && c.render_compositing != "scalable")
    cx.fail("render.depth_compositing",
            fmt::format("render.depth_compositing = \"{}\" applies only to render.compositing = "
                        "\"scalable\" (it is \"{}\"); leave it at \"auto\" or set "
                        "render.compositing = \"scalable\"",
                        c.render_depth_compositing, c.render_compositing));
  if (c.has_catalyst) checkCatalyst(cx, c);
  checkProbes(cx, c);
  for (std::size_t i = 0; i < c.obstacles.size(); ++i)
    checkBox(cx, fmt::format("obstacle[{}]", i), c.obstacles[i].box);

  double smallest = INFINITY;
  std::size_t which = 0;
  int axis = 0;
  for (std::size_t i = 0; i < c.fluids.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const double e = c.fluids[i].box.max[a] - c.fluids[i].box.min[a];
      if (e < smallest) {
        smallest = e;
        which = i;
        axis = a;
      }
    }
  }
  if (!c.fluids.empty() && !(c.spacing < smallest))
    cx.fail("particles.spacing",
            fmt::format("spacing {} m must be smaller than the smallest fluid box extent, {} m "
                        "(fluid[{}], axis {})",
                        c.spacing, smallest, which, axes[axis]));
  const int neighbours = latticeNeighbours(c.h_factor);
  if (neighbours < kMinLatticeNeighbours)
    cx.fail("sph.h_factor",
            fmt::format("h_factor = {} gives a particle at rest {} neighbour(s) within the kernel "
                        "support 2h = {:.4g} spacings; at least {} are needed (h_factor >= 0.71; "
                        "the default 1.2 gives {})",
                        c.h_factor, neighbours, 2 * c.h_factor, kMinLatticeNeighbours,
                        latticeNeighbours(1.2)));
  checkFluidPlacement(cx, c);
  checkEmitters(cx, c);
}

}  // namespace sph::config_detail
