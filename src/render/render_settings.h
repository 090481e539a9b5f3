// What the renderer needs from a scene, in SI units: camera, light, image size, distance-field
// and transfer-function settings (the [render] section; lengths given in units of the particle
// spacing are converted to metres here).
#pragma once

#include <string>

#include "core/scene_config.h"
#include "render/distance_field.h"

namespace sph {

struct RenderSettings {
  int width = 960, height = 540;
  float cam_pos[3], cam_target[3], cam_up[3];
  float fov_deg = 40;
  float light_dir[3];
  FieldSettings field;          // resolution, bounds, r (m), r_min (m)
  float iso = 0, edge = 0;      // m
  float water_color[3];
  float absorption = 2.5f;      // 1/m
  float samples_per_unit = 250;
  bool particle_bounds = true;  // ray bounds from the boxes around surface particles
  int refractions = 2;
  float ior = 1.33f;
  std::string environment = "sky";
  float floor_z = 0;            // checkered floor plane (container floor or domain bottom)
  float floor_min[2], floor_max[2];
  float domain_min[3], domain_max[3];
  float occupancy_cell = 0;     // m: coarse cell of the fluid occupancy grid (1.5 spacing)
  // Empty-space skipping in the raycast (raycast.frag.glsl): it gives the fixed step's frame
  // (byte for byte on llvmpipe), so it is no scene key; off only to compare against the fixed
  // step (tests, sph bench --render --fixed-step).
  bool skip_empty = true;
};

RenderSettings renderSettings(const SceneConfig& c);

}  // namespace sph
