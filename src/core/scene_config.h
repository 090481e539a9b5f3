// The validated scene: plain structs filled from a TOML file by the schema in config.cpp.
// Every field here corresponds to exactly one schema key (section.key), documented there with
// its unit, default and range; nothing downstream reads the TOML itself.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace sph {

using Vec3d = std::array<double, 3>;

struct BoxRegion {
  Vec3d min{0, 0, 0};  // m
  Vec3d max{0, 0, 0};  // m
};

struct FluidBlock {        // [[fluid]]
  BoxRegion box;           // fluid.min, fluid.max (m), required
  Vec3d velocity{0, 0, 0}; // fluid.velocity (m/s), default 0
};

struct ObstacleBox {       // [[obstacle]]
  BoxRegion box;           // obstacle.min, obstacle.max (m), required
};

// A nozzle that adds fluid particles while the run goes (src/core/emitters.h builds its lattice):
// a circular (radius) or rectangular (width x height) cross-section perpendicular to direction.
struct Emitter {                  // [[emitter]]
  Vec3d position{0, 0, 0};        // emitter.position (m), required: centre of the nozzle exit
  Vec3d direction{0, 0, -1};      // emitter.direction (1), required: jet direction (normalised)
  double radius = 0.0;            // emitter.radius (m): circular nozzle (or width and height)
  double width = 0.0;             // emitter.width (m): rectangular nozzle, across (horizontal)
  double height = 0.0;            // emitter.height (m): rectangular nozzle, up
  double speed = 0.0;             // emitter.speed (m/s) (or volume_flow_rate)
  double volume_flow_rate = 0.0;  // emitter.volume_flow_rate (m^3/s): sets the speed
  double start = 0.0;             // emitter.start (s): first layer
  double stop = 0.0;              // emitter.stop (s): no layer from then on; 0 = never
};

struct PointProbe {             // [[probe]]
  std::string name;              // probe.name, required: [A-Za-z0-9_], unique among probes/gauges
  Vec3d position{0, 0, 0};       // probe.position (m), required
  std::string quantity = "pressure";  // probe.quantity: pressure | velocity | density
  double diameter = 0;           // probe.diameter (m): a sensor disc on a wall face, the mean
                                 // pressure over it (core/wall_sensor.h); 0 = a point, [0, 10]
};

struct HeightGauge {            // [[gauge]]
  std::string name;              // gauge.name, required
  double x = 0, y = 0;           // gauge.x, gauge.y (m), required
  double z0 = 0;                 // gauge.z0 (m): height is measured above this level
  std::string method = "fraction";  // gauge.method: fraction (the kernel-interpolated fluid
                                 // fraction falls below 1/2) | highest (the highest particle)
};

struct SceneConfig {
  std::string name;                  // scene.name, default: file stem
  std::string description;           // scene.description, default ""

  BoxRegion domain;                  // domain.min, domain.max (m), required
  std::string outflow = "stop";      // domain.outflow: stop (a fluid particle leaving the domain
                                     // stops the run, exit 3) | remove (it leaves the run)

  double spacing = 0.0;              // particles.spacing (m), required, (0, 1]

  std::vector<FluidBlock> fluids;    // [[fluid]], at least one
  bool has_container = false;        // [container] present
  BoxRegion container;               // container.min, container.max (m): inner faces of the walls
  bool container_open_top = true;    // container.open_top
  int container_layers = 0;          // container.layers, [0, 8]; 0 = ceil(2h / spacing)
  std::vector<ObstacleBox> obstacles;  // [[obstacle]]
  std::vector<Emitter> emitters;     // [[emitter]]

  Vec3d gravity{0, 0, -9.81};        // physics.gravity (m/s^2)
  double rest_density = 1000.0;      // physics.rest_density (kg/m^3), [1, 1e5]
  double viscosity_alpha = 0.02;     // physics.viscosity_alpha (1), [0, 1]; 0 disables

  std::string kernel = "cubic_spline";  // sph.kernel: cubic_spline | wendland_c2
  double h_factor = 1.2;             // sph.h_factor (1): h = h_factor * spacing, [0.5, 3]
  int max_block_particles = 16;      // sph.max_block_particles (1): N, [8, 1024]
  std::string density = "summation";  // sph.density: summation | continuity (WCSPH)
  std::string density_diffusion = "none";  // sph.density_diffusion: none | molteni | fourtakas
                                     // (kernels/density_rate.cuh; needs continuity)
  double density_diffusion_coefficient = 0.1;  // sph.density_diffusion_coefficient (1): delta,
                                     // (0, 1]
  std::string wall_density = "rest";  // sph.wall_density: rest | extrapolated (pair_terms.cuh)
  std::string shifting = "none";     // sph.shifting: none | fickian (kernels/shifting.cuh)
  double shifting_coefficient = 4.0;  // sph.shifting_coefficient (1): A, (0, 20]
  double shifting_surface_divergence = 2.5;  // sph.shifting_surface_divergence (1): div r
                                     // below which a particle is on the free surface, [1.5, 3]

  std::string solver = "wcsph";      // solver.method: wcsph | pcisph
  double density_error = 0.01;       // solver.density_error (1): PCISPH target max compression
                                     // (rho* - rho0) / rho0, (0, 0.1]
  int max_iterations = 50;           // solver.max_iterations (1): PCISPH iteration cap, [1, 1000]
  int min_iterations = 3;            // solver.min_iterations (1): PCISPH iterations at least, [1, 1000]
  bool adaptive_dt = true;           // solver.adaptive_dt: PCISPH retries a step with a smaller dt
                                     // when the cap is reached above the target (solver.h)
  bool warm_start = false;           // solver.warm_start: PCISPH pressure starts each step from
                                     // the previous step's (true) or from 0 (false, the paper)
  double max_speed = 0.0;            // eos.max_speed (m/s): 0 = sqrt(2 g H_fluid), [0, 1e3]
  double sound_speed_factor = 10.0;  // eos.sound_speed_factor (1): c0 = f * max_speed, [1, 100]
  int gamma = 7;                     // eos.gamma (1), [1, 7]
  bool clamp_negative_pressure = true;  // eos.clamp_negative

  double end_time = 1.0;             // time.end (s), (0, 1e6]
  double cfl = 0.4;                  // time.cfl (1), (0, 2]
  double dt_max = 1e-3;              // time.dt_max (s), (0, 1]
  long long max_steps = 0;           // time.max_steps (1): 0 = unlimited

  double output_interval = 0.02;     // output.interval (s), [0, 1e6]; 0 disables output
  std::vector<std::string> fields{"position", "velocity", "density", "pressure", "id"};
                                     // output.fields: subset of position, velocity, density,
                                     // pressure, id (position always written)

  double surface_com_threshold = 0.25;  // surface.com_threshold (1, in units of h), [0, 2]
  int surface_min_neighbours = 20;      // surface.min_neighbours (1), [0, 1000]

  double density_max_ratio = 1.5;    // guards.density_max_ratio (1): rho <= ratio * rho0, (1, 100]
  double density_min_ratio = 0.0;    // guards.density_min_ratio (1): rho >= ratio * rho0, [0, 1)

  double rebalance_threshold = 0.1;  // distribution.rebalance_threshold (1): MPI ranks re-split the
                                     // key range when max/mean load - 1 exceeds it, (0, 10]
  double wall_weight = 0.1;          // distribution.wall_weight (1): the load of a wall particle
                                     // against a fluid one's, [0, 1]
  bool overlap_exchange = true;       // distribution.overlap: split the density passes around their
                                     // ghost refresh (src/dist/domain.h)
  std::string interior_during_exchange = "auto";  // distribution.interior_during_exchange:
                                                  // auto | on | off, the interior pieces' fluid
                                                  // density during the ghost exchange

  // [render] (paper section 4): frames of the free surface through the headless EGL raycaster.
  long long render_interval = 0;     // render.interval (1): a PNG frame every k steps, 0 = off
  int render_width = 960;            // render.width (1), [16, 8192]
  int render_height = 540;           // render.height (1), [16, 8192]
  Vec3d camera_position{2.05, -1.3, 1.1};  // render.camera_position (m)
  Vec3d camera_target{0.75, 0.3, 0.22};        // render.camera_target (m)
  Vec3d camera_up{0, 0, 1};          // render.camera_up (1)
  double camera_fov = 45.0;          // render.camera_fov (deg), vertical, [5, 150]
  Vec3d light_direction{-0.35, -0.55, 1.0};  // render.light_direction (1): towards the light
  int field_resolution = 128;        // render.field_resolution (1), [16, 512]
  std::string field_bounds = "fluid";  // render.field_bounds: fluid | domain
  double render_radius = 2.5;        // render.radius (1, in units of spacing): box half-width r
  double render_iso = 1.5;           // render.iso (1, in units of spacing): surface distance
  double render_edge = 0.4;          // render.edge (1, in units of spacing): soft edge of the TF
  Vec3d water_color{0.01, 0.07, 0.12};  // render.water_color (1): linear RGB
  double absorption = 8.0;           // render.absorption (1/m)
  double samples_per_unit = 250.0;   // render.samples_per_unit (1): per longest volume side
  std::string ray_bounds = "particles";  // render.ray_bounds: particles | volume
  int refractions = 2;               // render.refractions (1), [0, 8]
  double ior = 1.33;                 // render.ior (1), [1, 3]
  std::string environment = "sky";   // render.environment: "sky" or an equirectangular PNG path
  std::string render_compositing = "exact";  // render.compositing: exact | scalable
  // render.depth_compositing: auto | binary_swap | direct_send (scalable compositing's images)
  std::string render_depth_compositing = "auto";
  // [catalyst] (src/io/catalyst_adaptor.h): ParaView Catalyst pipelines in situ; output only,
  // so a restart may add, change or drop them (app/run_control.h: restartSceneHash).
  bool has_catalyst = false;         // [catalyst] present
  std::vector<std::string> catalyst_scripts;  // catalyst.scripts, required in [catalyst]: Python
                                     // pipeline files (paths as given, from the working folder)
  long long catalyst_interval = 1;   // catalyst.interval (1): every this many steps, [1, 1e9]
  // Probes (src/solver/probes.h): sampled into OUTDIR/probes.csv.
  std::vector<PointProbe> probes;    // [[probe]]
  std::vector<HeightGauge> gauges;   // [[gauge]]
  int probe_interval_steps = 1;      // probes.interval_steps (1): sample every this many steps
  bool surge_front = false;          // probes.surge_front: write the fluid front position
  Vec3d front_direction{1, 0, 0};    // probes.front_direction (1): the front is max d.(x - o)
  Vec3d front_origin{0, 0, 0};       // probes.front_origin (m): o
  double front_max_height = 0.0;     // probes.front_max_height (m): only fluid with z - o_z below
                                     // this counts (0 = all fluid)
  bool density_stats = false;        // probes.density: max/mean density deviation columns

  long long checkpoint_interval_steps = 0;  // checkpoint.interval_steps (1): 0 = off, [0, 1e9]
  int checkpoint_keep = 3;           // checkpoint.keep (1): checkpoints kept, [1, 100]
  double checkpoint_wall_limit = 0.0;  // checkpoint.wall_limit (s): checkpoint and stop after this
                                     // much wall time, 0 = none, [0, 1e7]

  // The particle count changes during the run (emitters add, outflow removes): the staged
  // redistribution runs on one rank too (src/dist/domain.h). Closed scenes pay nothing.
  bool openScene() const { return !emitters.empty() || outflow == "remove"; }
};

}  // namespace sph
