#include "render/render_settings.h"

#include <algorithm>
#include <cmath>

namespace sph {

RenderSettings renderSettings(const SceneConfig& c) {
  RenderSettings s;
  const float dx = float(c.spacing);
  s.width = c.render_width;
  s.height = c.render_height;
  for (int a = 0; a < 3; ++a) {
    s.cam_pos[a] = float(c.camera_position[a]);
    s.cam_target[a] = float(c.camera_target[a]);
    s.cam_up[a] = float(c.camera_up[a]);
    s.light_dir[a] = float(c.light_direction[a]);
    s.water_color[a] = float(c.water_color[a]);
    s.domain_min[a] = float(c.domain.min[a]);
    s.domain_max[a] = float(c.domain.max[a]);
  }
  s.fov_deg = float(c.camera_fov);
  s.field.resolution = c.field_resolution;
  s.field.domain_bounds = c.field_bounds == "domain";
  s.field.r = float(c.render_radius) * dx;
  s.iso = float(c.render_iso) * dx;
  s.edge = float(c.render_edge) * dx;
  s.absorption = float(c.absorption);
  s.samples_per_unit = float(c.samples_per_unit);
  s.particle_bounds = c.ray_bounds == "particles";
  s.refractions = c.refractions;
  s.ior = float(c.ior);
  s.environment = c.environment;
  s.occupancy_cell = 1.5f * dx;
  // r_min (paper 4.2): below iso - edge every distance maps to full opacity; the gradient's
  // central differences reach one voxel further (set once the voxel is known, see
  // FrameRenderer), so only that much below it must stay exact.
  s.field.r_min = std::max(0.0f, s.iso - s.edge);
  const BoxRegion& box = c.has_container ? c.container : c.domain;
  s.floor_z = float(box.min[2]);
  for (int a = 0; a < 2; ++a) s.floor_min[a] = float(box.min[a]), s.floor_max[a] = float(box.max[a]);
  return s;
}

}  // namespace sph
