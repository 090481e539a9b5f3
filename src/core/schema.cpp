// The scene schema table; see schema.h. The defaults are those of SceneConfig's initialisers
// (read back through the getters), so the struct and the table cannot disagree.
#include "core/schema.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>

namespace sph::schema {

// ---- ranges ------------------------------------------------------------------------------------

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (has_lo && !(lo_inclusive ? v >= lo : v > lo)) return false;
  if (has_hi && !(hi_inclusive ? v <= hi : v < hi)) return false;
  return true;
}

std::string Range::text() const {
  if (!any()) return "";
  std::string s = has_lo ? (lo_inclusive ? "[" : "(") + fmt::format("{}", lo) : "(-inf";
  s += ", ";
  s += has_hi ? fmt::format("{}", hi) + (hi_inclusive ? "]" : ")") : "inf)";
  return s;
}

Range closed(double lo, double hi) { return Range{true, true, lo, true, true, hi}; }
Range openClosed(double lo, double hi) { return Range{true, false, lo, true, true, hi}; }
Range closedOpen(double lo, double hi) { return Range{true, true, lo, true, false, hi}; }
Range atLeast(double lo) { return Range{true, true, lo, false, true, 0.0}; }

// ---- setters and getters -----------------------------------------------------------------------

namespace {

template <double SceneConfig::*M>
void setD(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.number;
}
template <double SceneConfig::*M>
Value getD(const SceneConfig& c, std::size_t) {
  Value v;
  v.number = c.*M;
  return v;
}

template <int SceneConfig::*M>
void setI(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = static_cast<int>(v.integer);
}
template <int SceneConfig::*M>
Value getI(const SceneConfig& c, std::size_t) {
  Value v;
  v.integer = c.*M;
  return v;
}

template <long long SceneConfig::*M>
void setL(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.integer;
}
template <long long SceneConfig::*M>
Value getL(const SceneConfig& c, std::size_t) {
  Value v;
  v.integer = c.*M;
  return v;
}

template <bool SceneConfig::*M>
void setB(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.boolean;
}
template <bool SceneConfig::*M>
Value getB(const SceneConfig& c, std::size_t) {
  Value v;
  v.boolean = c.*M;
  return v;
}

template <std::string SceneConfig::*M>
void setS(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.text;
}
template <std::string SceneConfig::*M>
Value getS(const SceneConfig& c, std::size_t) {
  Value v;
  v.text = c.*M;
  return v;
}

template <Vec3d SceneConfig::*M>
void setV(SceneConfig& c, std::size_t, const Value& v) {
  c.*M = v.vec;
}
template <Vec3d SceneConfig::*M>
Value getV(const SceneConfig& c, std::size_t) {
  Value v;
  v.vec = c.*M;
  return v;
}

// A BoxRegion corner of a top-level member (domain, container).
template <BoxRegion SceneConfig::*B, Vec3d BoxRegion::*M>
void setBox(SceneConfig& c, std::size_t, const Value& v) {
  (c.*B).*M = v.vec;
}
template <BoxRegion SceneConfig::*B, Vec3d BoxRegion::*M>
Value getBox(const SceneConfig& c, std::size_t) {
  Value v;
  v.vec = (c.*B).*M;
  return v;
}

Value vecValue(const Vec3d& a) {
  Value v;
  v.vec = a;
  return v;
}

// output.fields: duplicates dropped, "position" always present (first when it was omitted).
void setFields(SceneConfig& c, std::size_t, const Value& v) {
  std::vector<std::string> out;
  for (const auto& f : v.list) {
    bool seen = false;
    for (const auto& o : out) seen = seen || o == f;
    if (!seen) out.push_back(f);
  }
  bool has_position = false;
  for (const auto& o : out) has_position = has_position || o == "position";
  if (!has_position) out.insert(out.begin(), "position");
  c.fields = out;
}
Value getFields(const SceneConfig& c, std::size_t) {
  Value v;
  v.list = c.fields;
  return v;
}

Value textValue(const std::string& t) {
  Value v;
  v.text = t;
  return v;
}
Value numberValue(double d) {
  Value v;
  v.number = d;
  return v;
}

const std::vector<std::string> kNone;

}  // namespace

// ---- the table ---------------------------------------------------------------------------------

const std::vector<Section>& sections() {
  static const std::vector<Section> s{
      {"scene", SectionKind::Table, 0, "scene identification"},
      {"domain", SectionKind::Table, 0, "simulation domain (particles leaving it are removed)"},
      {"particles", SectionKind::Table, 0, "particle sampling"},
      {"container", SectionKind::OptionalTable, 0, "optional box of boundary particles"},
      {"physics", SectionKind::Table, 0, "physical constants"},
      {"sph", SectionKind::Table, 0, "SPH discretisation"},
      {"solver", SectionKind::Table, 0, "pressure solver (WCSPH or PCISPH)"},
      {"eos", SectionKind::Table, 0, "equation of state (Tait)"},
      {"time", SectionKind::Table, 0, "time stepping"},
      {"output", SectionKind::Table, 0, "HDF5/XDMF output"},
      {"surface", SectionKind::Table, 0, "free-surface detection"},
      {"guards", SectionKind::Table, 0, "run-time sanity guards"},
      {"distribution", SectionKind::Table, 0, "MPI domain decomposition"},
      {"checkpoint", SectionKind::Table, 0, "restart checkpoints (sph run --restart)"},
      {"render", SectionKind::Table, 0, "headless frames: surface, distance field, raycasting"},
      {"catalyst", SectionKind::OptionalTable, 0,
       "ParaView Catalyst pipelines in situ (builds with SPH_ENABLE_CATALYST)"},
      {"fluid", SectionKind::ArrayOfTables, 0,
       "boxes filled with fluid particles (one or more, unless an [[emitter]] brings the water)"},
      {"obstacle", SectionKind::ArrayOfTables, 0, "solid boxes of boundary particles"},
      {"emitter", SectionKind::ArrayOfTables, 0,
       "nozzles adding fluid particles during the run (jets, inflow)"},
      {"probes", SectionKind::Table, 0, "probe sampling into OUTDIR/probes.csv"},
      {"probe", SectionKind::ArrayOfTables, 0, "point probes (pressure, velocity or density)"},
      {"gauge", SectionKind::ArrayOfTables, 0, "water-height gauges at (x, y)"},
  };
  return s;
}

const std::vector<Key>& keys() {
  using T = Type;
  using C = SceneConfig;
  const Range none{};
  static const std::vector<Key> k{
      // scene
      {"scene", "name", T::String, "", false, "file stem", none, kNone,
       "scene name: the default output folder out/<name> and metadata; 1-64 of A-Z a-z 0-9 . _ -, "
       "not starting with . or -", setS<&C::name>, getS<&C::name>},
      {"scene", "description", T::String, "", false, nullptr, none, kNone, "free-text description",
       setS<&C::description>, getS<&C::description>},
      // domain
      {"domain", "min", T::Vec3, "m", true, nullptr, none, kNone, "lower corner of the domain",
       setBox<&C::domain, &BoxRegion::min>, getBox<&C::domain, &BoxRegion::min>},
      {"domain", "max", T::Vec3, "m", true, nullptr, none, kNone, "upper corner of the domain",
       setBox<&C::domain, &BoxRegion::max>, getBox<&C::domain, &BoxRegion::max>},
      {"domain", "outflow", T::Enum, "", false, nullptr, none, {"stop", "remove"},
       "a fluid particle leaving the domain: stop the run (exit 3, naming it) or remove it from "
       "the run (counted)",
       setS<&C::outflow>, getS<&C::outflow>},
      // particles
      {"particles", "spacing", T::Number, "m", true, nullptr, openClosed(0, 1), kNone,
       "initial particle spacing dx", setD<&C::spacing>, getD<&C::spacing>},
      // container
      {"container", "min", T::Vec3, "m", true, nullptr, none, kNone,
       "lower corner of the container's inner wall faces", setBox<&C::container, &BoxRegion::min>,
       getBox<&C::container, &BoxRegion::min>},
      {"container", "max", T::Vec3, "m", true, nullptr, none, kNone,
       "upper corner of the container's inner wall faces", setBox<&C::container, &BoxRegion::max>,
       getBox<&C::container, &BoxRegion::max>},
      {"container", "open_top", T::Bool, "", false, nullptr, none, kNone, "leave out the top wall",
       setB<&C::container_open_top>, getB<&C::container_open_top>},
      {"container", "layers", T::Integer, "1", false, nullptr, closed(0, 8), kNone,
       "boundary particle layers per wall and obstacle face; 0 = enough to cover the support "
       "radius (walls then continue the fluid lattice; thinner walls use Akinci volumes)", setI<&C::container_layers>,
       getI<&C::container_layers>},
      // physics
      {"physics", "gravity", T::Vec3, "m/s^2", false, nullptr, none, kNone,
       "gravitational acceleration", setV<&C::gravity>, getV<&C::gravity>},
      {"physics", "rest_density", T::Number, "kg/m^3", false, nullptr, closed(1, 1e5), kNone,
       "rest density rho0", setD<&C::rest_density>, getD<&C::rest_density>},
      {"physics", "viscosity_alpha", T::Number, "1", false, nullptr, closed(0, 1), kNone,
       "artificial viscosity coefficient (0 disables)", setD<&C::viscosity_alpha>,
       getD<&C::viscosity_alpha>},
      // sph
      {"sph",
       "kernel",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"cubic_spline", "wendland_c2"},
       "smoothing kernel",
       setS<&C::kernel>,
       getS<&C::kernel>},
      {"sph", "h_factor", T::Number, "1", false, nullptr, closed(0.5, 3), kNone,
       "smoothing length h = h_factor * spacing", setD<&C::h_factor>, getD<&C::h_factor>},
      {"sph", "max_block_particles", T::Integer, "1", false, nullptr, closed(8, 1024), kNone,
       "maximum particles per neighbour block", setI<&C::max_block_particles>,
       getI<&C::max_block_particles>},
      {"sph",
       "density",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"summation", "continuity"},
       "WCSPH fluid density: summation (rho = sum_j m_j W_ij from the positions every step, the "
       "paper) or continuity (drho/dt = sum_j m_j (v_i - v_j) . grad W_ij, integrated; starts "
       "from the hydrostatic density of the water above each particle); PCISPH needs summation",
       setS<&C::density>, getS<&C::density>},
      {"sph",
       "density_diffusion",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"none", "molteni", "fourtakas"},
       "density diffusion term of the continuity equation (delta-SPH; needs sph.density = "
       "\"continuity\"): molteni (Molteni & Colagrossi 2009: 2 delta h c0 sum_j (rho_j - rho_i) "
       "(r_ji . grad W_ij) / |r_ij|^2 V_j over fluid neighbours) or fourtakas (Fourtakas et al. "
       "2019: the same on the density minus its hydrostatic part, so water at rest has no flux)",
       setS<&C::density_diffusion>, getS<&C::density_diffusion>},
      {"sph", "density_diffusion_coefficient", T::Number, "1", false, nullptr, openClosed(0, 1),
       kNone, "delta of the density diffusion term (0.1 is Molteni & Colagrossi's value)",
       setD<&C::density_diffusion_coefficient>, getD<&C::density_diffusion_coefficient>},
      {"sph",
       "wall_density",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"rest", "extrapolated"},
       "density of the wall particles in the fluid density sum: rest (their mass psi_b at the "
       "rest density, the paper) or extrapolated (their volume psi_b / rho0 at the fluid "
       "particle's own density continued by the hydrostatic gradient, so fluid at a wall reads "
       "the density of the water it is part of; kernels/pair_terms.cuh); extrapolated needs "
       "solver.method = \"wcsph\" and sph.density = \"summation\"",
       setS<&C::wall_density>, getS<&C::wall_density>},
      {"sph",
       "shifting",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"none", "fickian"},
       "particle shifting: none (the paper) or fickian (Lind et al. 2012: each step a fluid "
       "particle inside the fluid also moves by -A h |v| dt grad C, C the kernel sum with Sun et "
       "al. 2017's anti-clumping weight, down the concentration gradient into the voids; not at "
       "the free surface, where the position divergence is below "
       "sph.shifting_surface_divergence; kernels/shifting.cuh); fickian needs solver.method = "
       "\"wcsph\" and sph.density = \"summation\"",
       setS<&C::shifting>, getS<&C::shifting>},
      {"sph", "shifting_coefficient", T::Number, "1", false, nullptr, openClosed(0, 20), kNone,
       "A of the shift -A h |v| dt grad C (Lind et al. 2012 use 1 to 6)",
       setD<&C::shifting_coefficient>, getD<&C::shifting_coefficient>},
      {"sph", "shifting_surface_divergence", T::Number, "1", false, nullptr, closed(1.5, 3), kNone,
       "position divergence div r = -sum_j V_j r_ij . grad W_ij below which a fluid particle is "
       "on the free surface and does not shift (3 in a full support; on the rest lattice at "
       "h = 1.2 spacing 2.95 inside, 2.05 in the top layer)",
       setD<&C::shifting_surface_divergence>, getD<&C::shifting_surface_divergence>},
      // solver
      {"solver",
       "method",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"wcsph", "pcisph"},
       "pressure solver: wcsph (weakly compressible, Tait; dt from the speed of sound) or pcisph "
       "(Solenthaler & Pajarola 2009: predictive-corrective pressure iterations; dt from the flow "
       "speed, time.cfl * h / max |v|, and the force criterion, not from the speed of sound)",
       setS<&C::solver>,
       getS<&C::solver>},
      {"solver", "density_error", T::Number, "1", false, nullptr, openClosed(0, 0.1), kNone,
       "PCISPH: target of the largest relative compression (rho* - rho0) / rho0 of a fluid "
       "particle; iterations stop below it",
       setD<&C::density_error>, getD<&C::density_error>},
      {"solver", "max_iterations", T::Integer, "1", false, nullptr, closed(1, 1000), kNone,
       "PCISPH: iteration cap per step (a step that reaches it without meeting "
       "solver.density_error logs a warning)",
       setI<&C::max_iterations>, getI<&C::max_iterations>},
      {"solver", "min_iterations", T::Integer, "1", false, nullptr, closed(1, 1000), kNone,
       "PCISPH: iterations per step at least", setI<&C::min_iterations>,
       getI<&C::min_iterations>},
      {"solver", "adaptive_dt", T::Bool, "", false, nullptr, none, kNone,
       "PCISPH: a step whose solve reaches solver.max_iterations above solver.density_error is "
       "taken again with a smaller dt, and dt grows back by 2% per step while the solve "
       "converges within a quarter of the cap (Ihmsen et al. 2010); false keeps dt from "
       "time.cfl and time.dt_max alone",
       setB<&C::adaptive_dt>, getB<&C::adaptive_dt>},
      {"solver", "warm_start", T::Bool, "", false, nullptr, none, kNone,
       "PCISPH: start each step's pressure from the previous step's instead of 0 (the paper)",
       setB<&C::warm_start>, getB<&C::warm_start>},
      // eos
      {"eos", "max_speed", T::Number, "m/s", false, nullptr, closed(0, 1e3), kNone,
       "expected maximum flow speed (0 = sqrt(2 g H) of the fluid)", setD<&C::max_speed>,
       getD<&C::max_speed>},
      {"eos", "sound_speed_factor", T::Number, "1", false, nullptr, closed(1, 100), kNone,
       "sound speed c0 = factor * max_speed", setD<&C::sound_speed_factor>,
       getD<&C::sound_speed_factor>},
      {"eos", "gamma", T::Integer, "1", false, nullptr, closed(1, 7), kNone, "Tait exponent",
       setI<&C::gamma>, getI<&C::gamma>},
      {"eos", "clamp_negative", T::Bool, "", false, nullptr, none, kNone,
       "clamp negative pressure to zero", setB<&C::clamp_negative_pressure>,
       getB<&C::clamp_negative_pressure>},
      // time
      {"time", "end", T::Number, "s", false, nullptr, openClosed(0, 1e6), kNone,
       "simulated end time", setD<&C::end_time>, getD<&C::end_time>},
      {"time", "cfl", T::Number, "1", false, nullptr, openClosed(0, 2), kNone,
       "CFL number: dt <= cfl h / (c0 + max |v|) for wcsph, dt <= cfl h / max |v| for pcisph",
       setD<&C::cfl>, getD<&C::cfl>},
      {"time", "dt_max", T::Number, "s", false, nullptr, openClosed(0, 1), kNone,
       "largest time step", setD<&C::dt_max>, getD<&C::dt_max>},
      {"time", "max_steps", T::Integer, "1", false, nullptr, atLeast(0), kNone,
       "step limit (0 = unlimited)", setL<&C::max_steps>, getL<&C::max_steps>},
      // output
      {"output", "interval", T::Number, "s", false, nullptr, closed(0, 1e6), kNone,
       "simulated time between outputs (0 disables output)", setD<&C::output_interval>,
       getD<&C::output_interval>},
      {"output",
       "fields",
       T::StringList,
       "",
       false,
       "all",
       none,
       {"position", "velocity", "density", "pressure", "id"},
       "particle fields written (position always)",
       setFields,
       getFields},
      // surface
      {"surface", "com_threshold", T::Number, "1", false, nullptr, closed(0, 2), kNone,
       "centre-of-mass offset threshold, in units of h", setD<&C::surface_com_threshold>,
       getD<&C::surface_com_threshold>},
      {"surface", "min_neighbours", T::Integer, "1", false, nullptr, closed(0, 1000), kNone,
       "particles with fewer neighbours are surface", setI<&C::surface_min_neighbours>,
       getI<&C::surface_min_neighbours>},
      // guards
      {"guards", "density_max_ratio", T::Number, "1", false, nullptr, openClosed(1, 100), kNone,
       "abort when rho > ratio * rho0", setD<&C::density_max_ratio>, getD<&C::density_max_ratio>},
      {"guards", "density_min_ratio", T::Number, "1", false, nullptr, closedOpen(0, 1), kNone,
       "abort when rho < ratio * rho0", setD<&C::density_min_ratio>, getD<&C::density_min_ratio>},
      // distribution
      {"distribution", "rebalance_threshold", T::Number, "1", false, nullptr, openClosed(0, 10),
       kNone, "re-split the Z-order key range over the MPI ranks when max/mean load - 1 exceeds this",
       setD<&C::rebalance_threshold>, getD<&C::rebalance_threshold>},
      {"distribution", "wall_weight", T::Number, "1", false, nullptr, closed(0, 1), kNone,
       "load of a wall particle relative to a fluid particle when the ranks' key ranges are "
       "balanced (walls only take part in the wall-pressure pass)",
       setD<&C::wall_weight>, getD<&C::wall_weight>},
      {"distribution", "overlap", T::Bool, "", false, nullptr, none, kNone,
       "MPI: run each density pass over the pieces holding ghost exports first and send their "
       "refresh while the rest of the pass runs; false runs the whole pass, then the refresh "
       "(results are bitwise the same)",
       setB<&C::overlap_exchange>, getB<&C::overlap_exchange>},
      {"distribution", "interior_during_exchange", T::Enum, "", false, nullptr, none,
       {"auto", "on", "off"},
       "MPI with overlap, WCSPH with the summed density: compute the fluid density of the pieces "
       "no ghost reaches while the ghost records are exchanged; auto: on where the passes run "
       "on a device beside the host (CUDA ranks), off on CPU ranks, where it delays the pieces "
       "the peers wait for (results are bitwise the same either way)",
       setS<&C::interior_during_exchange>, getS<&C::interior_during_exchange>},
      // checkpoint
      {"checkpoint", "interval_steps", T::Integer, "1", false, nullptr, closed(0, 1e9), kNone,
       "write a restart checkpoint every this many steps (0 = off)",
       setL<&C::checkpoint_interval_steps>, getL<&C::checkpoint_interval_steps>},
      {"checkpoint", "keep", T::Integer, "1", false, nullptr, closed(1, 100), kNone,
       "number of most recent checkpoints kept", setI<&C::checkpoint_keep>,
       getI<&C::checkpoint_keep>},
      {"checkpoint", "wall_limit", T::Number, "s", false, nullptr, closed(0, 1e7), kNone,
       "checkpoint and stop after this much wall-clock time (0 = none)",
       setD<&C::checkpoint_wall_limit>, getD<&C::checkpoint_wall_limit>},
      // render
      {"render", "interval", T::Integer, "1", false, nullptr, closed(0, 1e9), kNone,
       "write a PNG frame every this many steps into <out>/frames (0 = off)",
       setL<&C::render_interval>, getL<&C::render_interval>},
      {"render", "width", T::Integer, "1", false, nullptr, closed(16, 8192), kNone,
       "frame width in pixels", setI<&C::render_width>, getI<&C::render_width>},
      {"render", "height", T::Integer, "1", false, nullptr, closed(16, 8192), kNone,
       "frame height in pixels", setI<&C::render_height>, getI<&C::render_height>},
      {"render", "camera_position", T::Vec3, "m", false, nullptr, none, kNone, "camera position",
       setV<&C::camera_position>, getV<&C::camera_position>},
      {"render", "camera_target", T::Vec3, "m", false, nullptr, none, kNone,
       "point the camera looks at", setV<&C::camera_target>, getV<&C::camera_target>},
      {"render", "camera_up", T::Vec3, "1", false, nullptr, none, kNone, "camera up direction",
       setV<&C::camera_up>, getV<&C::camera_up>},
      {"render", "camera_fov", T::Number, "deg", false, nullptr, closed(5, 150), kNone,
       "vertical field of view", setD<&C::camera_fov>, getD<&C::camera_fov>},
      {"render", "light_direction", T::Vec3, "1", false, nullptr, none, kNone,
       "direction towards the (directional) light", setV<&C::light_direction>,
       getV<&C::light_direction>},
      {"render", "field_resolution", T::Integer, "1", false, nullptr, closed(16, 512), kNone,
       "distance-field voxels per axis (fluid bounds) or along the longest axis (domain)",
       setI<&C::field_resolution>, getI<&C::field_resolution>},
      {"render", "field_bounds", T::Enum, "", false, nullptr, none, {"fluid", "domain"},
       "distance-field box: around the surface particles, or the domain",
       setS<&C::field_bounds>, getS<&C::field_bounds>},
      {"render", "radius", T::Number, "1", false, nullptr, openClosed(0, 8), kNone,
       "half-width r of the box rasterised around each surface particle, in units of spacing "
       "(band up to r sqrt 3)", setD<&C::render_radius>, getD<&C::render_radius>},
      {"render", "iso", T::Number, "1", false, nullptr, openClosed(0, 8), kNone,
       "distance from the surface particles at which the water surface is drawn, in units of "
       "spacing (must be < radius)", setD<&C::render_iso>, getD<&C::render_iso>},
      {"render", "edge", T::Number, "1", false, nullptr, closed(0, 4), kNone,
       "transfer function: opacity falls from full to zero over iso -/+ edge (units of spacing)",
       setD<&C::render_edge>, getD<&C::render_edge>},
      {"render", "water_color", T::Vec3, "1", false, nullptr, none, kNone,
       "transfer function colour (linear RGB in [0, 1])", setV<&C::water_color>,
       getV<&C::water_color>},
      {"render", "absorption", T::Number, "1/m", false, nullptr, closed(0, 1e4), kNone,
       "opacity per metre of water (transfer function)", setD<&C::absorption>,
       getD<&C::absorption>},
      {"render", "samples_per_unit", T::Number, "1", false, nullptr, closed(8, 4096), kNone,
       "ray samples per unit, the unit being the longest side of the field's box",
       setD<&C::samples_per_unit>, getD<&C::samples_per_unit>},
      {"render", "ray_bounds", T::Enum, "", false, nullptr, none, {"particles", "volume"},
       "ray start/end: boxes around the surface particles (geometry shader) or the field's box",
       setS<&C::ray_bounds>, getS<&C::ray_bounds>},
      {"render", "refractions", T::Integer, "1", false, nullptr, closed(0, 8), kNone,
       "refraction bounces per ray (0 = straight rays)", setI<&C::refractions>,
       getI<&C::refractions>},
      {"render", "ior", T::Number, "1", false, nullptr, closed(1, 3), kNone,
       "index of refraction of the water", setD<&C::ior>, getD<&C::ior>},
      {"render", "environment", T::String, "", false, nullptr, none, kNone,
       "environment map: \"sky\" (procedural) or an equirectangular PNG file",
       setS<&C::environment>, getS<&C::environment>},
      {"render", "compositing", T::Enum, "", false, nullptr, none, {"exact", "scalable"},
       "several MPI ranks: \"exact\" reduces every rank's whole distance field onto rank 0, "
       "which raycasts (the one-rank frame, bitwise); \"scalable\": every rank raycasts its own "
       "surface to colour and first-hit depth, the images are depth-composited onto rank 0 "
       "(surfaces behind another rank's first hit and refraction across ranks are lost; one "
       "rank: the one-rank frame)", setS<&C::render_compositing>,
       getS<&C::render_compositing>},
      {"render", "depth_compositing", T::Enum, "", false, nullptr, none,
       {"auto", "binary_swap", "direct_send"},
       "render.compositing = \"scalable\": how the ranks' images are combined; \"auto\" takes "
       "binary swap for a power-of-two rank count, else direct send (the same frame either "
       "way); binary_swap needs a power-of-two rank count",
       setS<&C::render_depth_compositing>, getS<&C::render_depth_compositing>},
      // [catalyst]
      {"catalyst", "scripts", T::StringList, "", true, nullptr, none, kNone,
       "ParaView Catalyst Python scripts (version 2: `# script-version: 2` as the first line, or "
       "version-1 coprocessing scripts), run in situ on every rank with each rank's owned "
       "particles; paths from the working folder; files they write go to <out>/catalyst",
       [](C& c, std::size_t, const Value& v) { c.catalyst_scripts = v.list; },
       [](const C& c, std::size_t) {
         Value v;
         v.list = c.catalyst_scripts;
         return v;
       }},
      {"catalyst", "interval", T::Integer, "1", false, nullptr, closed(1, 1e9), kNone,
       "hand the particles to the scripts every this many steps (and the initial state)",
       setL<&C::catalyst_interval>, getL<&C::catalyst_interval>},
      // [[fluid]]
      {"fluid", "min", T::Vec3, "m", true, nullptr, none, kNone, "lower corner of the fluid box",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).box.min = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).box.min); }},
      {"fluid", "max", T::Vec3, "m", true, nullptr, none, kNone, "upper corner of the fluid box",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).box.max = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).box.max); }},
      {"fluid", "velocity", T::Vec3, "m/s", false, nullptr, none, kNone, "initial velocity",
       [](C& c, std::size_t i, const Value& v) { c.fluids.at(i).velocity = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.fluids.at(i).velocity); }},
      // [[obstacle]]
      {"obstacle", "min", T::Vec3, "m", true, nullptr, none, kNone,
       "lower corner of the obstacle box",
       [](C& c, std::size_t i, const Value& v) { c.obstacles.at(i).box.min = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.obstacles.at(i).box.min); }},
      {"obstacle", "max", T::Vec3, "m", true, nullptr, none, kNone,
       "upper corner of the obstacle box",
       [](C& c, std::size_t i, const Value& v) { c.obstacles.at(i).box.max = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.obstacles.at(i).box.max); }},
      // [[emitter]]
      {"emitter", "position", T::Vec3, "m", true, nullptr, none, kNone,
       "centre of the nozzle exit",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).position = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.emitters.at(i).position); }},
      {"emitter", "direction", T::Vec3, "1", true, nullptr, none, kNone,
       "direction of the jet (normalised; not zero)",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).direction = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.emitters.at(i).direction); }},
      {"emitter", "radius", T::Number, "m", false, nullptr, closed(0, 1e3), kNone,
       "circular nozzle of this radius (or width and height; one of the two)",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).radius = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).radius); }},
      {"emitter", "width", T::Number, "m", false, nullptr, closed(0, 1e3), kNone,
       "rectangular nozzle: extent across the jet, horizontal (x for a vertical jet)",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).width = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).width); }},
      {"emitter", "height", T::Number, "m", false, nullptr, closed(0, 1e3), kNone,
       "rectangular nozzle: extent across the jet, upwards (y for a vertical jet)",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).height = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).height); }},
      {"emitter", "speed", T::Number, "m/s", false, nullptr, closed(0, 1e3), kNone,
       "speed of the water leaving the nozzle (or volume_flow_rate; one of the two)",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).speed = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).speed); }},
      {"emitter", "volume_flow_rate", T::Number, "m^3/s", false, nullptr, closed(0, 1e6), kNone,
       "volume of water per second, Q = n dx^2 U (n: the nozzle's lattice points); sets the speed",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).volume_flow_rate = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).volume_flow_rate); }},
      {"emitter", "start", T::Number, "s", false, nullptr, closed(0, 1e6), kNone,
       "time of the first layer",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).start = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).start); }},
      {"emitter", "stop", T::Number, "s", false, "0 (never)", closed(0, 1e6), kNone,
       "no layer is emitted from this time on; 0 = never stops",
       [](C& c, std::size_t i, const Value& v) { c.emitters.at(i).stop = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.emitters.at(i).stop); }},
      // [probes]
      {"probes", "interval_steps", T::Integer, "1", false, nullptr, closed(1, 1e9), kNone,
       "sample the probes every this many steps (each sample copies the particles to the host)",
       setI<&C::probe_interval_steps>, getI<&C::probe_interval_steps>},
      {"probes", "surge_front", T::Bool, "", false, nullptr, none, kNone,
       "write the fluid front position max d.(x - o) + dx/2", setB<&C::surge_front>,
       getB<&C::surge_front>},
      {"probes", "front_direction", T::Vec3, "1", false, nullptr, none, kNone,
       "direction d of the front (normalised)", setV<&C::front_direction>,
       getV<&C::front_direction>},
      {"probes", "front_origin", T::Vec3, "m", false, nullptr, none, kNone,
       "origin o the front is measured from", setV<&C::front_origin>, getV<&C::front_origin>},
      {"probes", "front_max_height", T::Number, "m", false, nullptr, closed(0, 1e6), kNone,
       "only fluid below this height above o counts for the front, so airborne splashes do not "
       "(0 = all fluid)",
       setD<&C::front_max_height>, getD<&C::front_max_height>},
      {"probes", "density", T::Bool, "", false, nullptr, none, kNone,
       "write the max compression and mean |rho - rho0| / rho0 of the fluid",
       setB<&C::density_stats>, getB<&C::density_stats>},
      // [[probe]]
      {"probe", "name", T::String, "", true, nullptr, none, kNone,
       "column name (letters, digits, _; unique)",
       [](C& c, std::size_t i, const Value& v) { c.probes.at(i).name = v.text; },
       [](const C& c, std::size_t i) { return textValue(c.probes.at(i).name); }},
      {"probe", "position", T::Vec3, "m", true, nullptr, none, kNone,
       "probe point (a wall sensor: on the wall's inner face)",
       [](C& c, std::size_t i, const Value& v) { c.probes.at(i).position = v.vec; },
       [](const C& c, std::size_t i) { return vecValue(c.probes.at(i).position); }},
      {"probe",
       "quantity",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"pressure", "velocity", "density"},
       "Shepard-normalised SPH interpolation of the fluid within the support radius",
       [](C& c, std::size_t i, const Value& v) { c.probes.at(i).quantity = v.text; },
       [](const C& c, std::size_t i) { return textValue(c.probes.at(i).quantity); }},
      {"probe", "diameter", T::Number, "m", false, nullptr, closed(0, 10), kNone,
       "wall pressure sensor area: a disc of this diameter on the wall face the probe lies on "
       "(container or obstacle), reading the mean pressure over points half a spacing apart in "
       "it; 0 = a point (quantity = \"pressure\" only)",
       [](C& c, std::size_t i, const Value& v) { c.probes.at(i).diameter = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.probes.at(i).diameter); }},
      // [[gauge]]
      {"gauge", "name", T::String, "", true, nullptr, none, kNone,
       "column name (letters, digits, _; unique)",
       [](C& c, std::size_t i, const Value& v) { c.gauges.at(i).name = v.text; },
       [](const C& c, std::size_t i) { return textValue(c.gauges.at(i).name); }},
      {"gauge", "x", T::Number, "m", true, nullptr, none, kNone, "gauge position x",
       [](C& c, std::size_t i, const Value& v) { c.gauges.at(i).x = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.gauges.at(i).x); }},
      {"gauge", "y", T::Number, "m", true, nullptr, none, kNone, "gauge position y",
       [](C& c, std::size_t i, const Value& v) { c.gauges.at(i).y = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.gauges.at(i).y); }},
      {"gauge", "z0", T::Number, "m", false, nullptr, none, kNone,
       "level the water height is measured from",
       [](C& c, std::size_t i, const Value& v) { c.gauges.at(i).z0 = v.number; },
       [](const C& c, std::size_t i) { return numberValue(c.gauges.at(i).z0); }},
      {"gauge",
       "method",
       T::Enum,
       "",
       false,
       nullptr,
       none,
       {"fraction", "highest"},
       "fraction: like a wave probe, the water level is where the fluid fraction sum_j V_j W "
       "on the vertical line at (x, y), going up from z0, first falls below 1/2 (droplets and "
       "thin sheets above the water do not count); highest: the highest fluid particle within h "
       "of the line, plus dx/2",
       [](C& c, std::size_t i, const Value& v) { c.gauges.at(i).method = v.text; },
       [](const C& c, std::size_t i) { return textValue(c.gauges.at(i).method); }},
  };
  return k;
}

std::string Key::path() const { return std::string(section) + "." + name; }

const Section* findSection(std::string_view name) {
  for (const auto& s : sections())
    if (name == s.name) return &s;
  return nullptr;
}

const Key* findKey(std::string_view section, std::string_view name) {
  for (const auto& k : keys())
    if (section == k.section && name == k.name) return &k;
  return nullptr;
}

std::vector<const Key*> keysOf(std::string_view section) {
  std::vector<const Key*> out;
  for (const auto& k : keys())
    if (section == k.section) out.push_back(&k);
  return out;
}

SceneConfig defaultsForHelp() {
  SceneConfig c;
  c.fluids.resize(1);
  c.obstacles.resize(1);
  c.emitters.resize(1);
  c.probes.resize(1);
  c.gauges.resize(1);
  return c;
}

// ---- formatting --------------------------------------------------------------------------------

std::string typeName(Type t) {
  switch (t) {
    case Type::Number:
      return "number";
    case Type::Integer:
      return "integer";
    case Type::Bool:
      return "bool";
    case Type::String:
      return "string";
    case Type::Enum:
      return "enum";
    case Type::Vec3:
      return "vec3";
    case Type::StringList:
      return "string list";
  }
  return "?";
}

std::string typeDescription(const Key& k) {
  std::string s;
  switch (k.type) {
    case Type::Number:
      s = "number";
      break;
    case Type::Integer:
      s = "integer";
      break;
    case Type::Bool:
      s = "boolean";
      break;
    case Type::String:
      s = "string";
      break;
    case Type::Enum:
      s = "string";
      break;
    case Type::Vec3:
      s = "vec3 [x, y, z] of numbers";
      break;
    case Type::StringList:
      s = "list of strings";
      break;
  }
  if (k.unit[0] != '\0') s += fmt::format(" ({})", k.unit);
  return s;
}

std::string formatDouble(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = fmt::format("{}", v);  // shortest representation that reads back exactly
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

std::string quoteString(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7f)
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(u));
        else
          out += ch;
    }
  }
  return out + "\"";
}

std::string formatValue(const Key& k, const Value& v) {
  switch (k.type) {
    case Type::Number:
      return formatDouble(v.number);
    case Type::Integer:
      return std::to_string(v.integer);
    case Type::Bool:
      return v.boolean ? "true" : "false";
    case Type::String:
    case Type::Enum:
      return quoteString(v.text);
    case Type::Vec3:
      return fmt::format("[{}, {}, {}]", formatDouble(v.vec[0]), formatDouble(v.vec[1]),
                         formatDouble(v.vec[2]));
    case Type::StringList: {
      std::string s = "[";
      for (std::size_t i = 0; i < v.list.size(); ++i) s += (i ? ", " : "") + quoteString(v.list[i]);
      return s + "]";
    }
  }
  return "";
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? sep : "") + items[i];
  return s;
}

std::string rangeText(const Key& k) {
  if (k.type == Type::Enum) return join(k.allowed, " | ");
  if (k.type == Type::StringList)
    return k.allowed.empty() ? "" : "subset of {" + join(k.allowed, ", ") + "}";
  return k.range.text();
}

std::string defaultText(const Key& k) {
  if (k.required) return "required";
  if (k.default_note) return k.default_note;
  return formatValue(k, k.get(defaultsForHelp(), 0));
}

}  // namespace sph::schema
