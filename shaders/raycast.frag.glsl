#version 450 core
// Raycasting the partial distance field (paper 4.3). One ray per pixel from the camera, started
// and ended by the tight bounds (entry/exit textures) or the volume's box. Samples every
// step_len metres; the transfer function maps distance to RGBA (water colour, opacity that
// falls from 1 inside the iso-distance to 0 over 2 * tf_edge); front-to-back compositing with
// early termination. Where the ray crosses the iso-distance it is a water surface: the normal is
// the field's gradient by central differences, lit by Phong, reflecting the environment with
// Fresnel's weight (Schlick) and refracted (Snell) for up to max_refractions bounces. The
// partial field is empty (far) deep inside the water, so a coarse occupancy grid of all fluid
// particles tells whether a ray leaving the surface shell goes into air or into the water's
// interior (only the former is an interface).
// Scalable compositing (render.compositing = "scalable", src/render/scalable_compositor.h):
// the field texture is one rank's sub-box of the global grid (field_min, field_size; outside it
// the clamped edge voxels are far), the occupancy is every rank's, a ray inside the water runs on
// past this rank's particle boxes to the volume's exit (bounds_exit false: the water behind this
// rank's surfaces may belong to another rank), one in air ends where those boxes end, and
// hit_depth gives the depth compositing its key: the camera distance of the first surface
// crossing, kTintOnly where the ray only took colour from a surface's soft edge, kNoHit where
// it saw nothing but the background.
in vec2 uv;
layout(location = 0) out vec4 frag;
layout(location = 1) out float hit_depth;

uniform sampler3D field;      // distance to the nearest surface particle (m), far outside the band
uniform sampler3D occupancy;  // 1 where a fluid particle lies in the coarse cell
uniform sampler2D ray_enter;  // distance along the ray to the nearest particle box (bounds mode)
uniform sampler2D ray_exit;
uniform sampler2D env_map;    // equirectangular environment image (env_mode 1)
uniform bool use_bounds;
uniform bool bounds_exit;     // end rays at the farthest particle box (else at the volume's exit)
uniform int env_mode;         // 0 procedural sky, 1 image

uniform vec3 cam_pos, cam_forward, cam_right, cam_up;
uniform float tan_half_fov, aspect;
uniform vec3 vol_min, vol_size;   // ray and occupancy box (m): the global field grid's
uniform vec3 field_min, field_size;  // the field texture's box (m): vol_min, vol_size or a sub-box
uniform vec3 texel;               // one voxel in field texture coordinates
uniform float step_len;           // m
uniform int max_steps;
uniform float iso, tf_edge;       // m
uniform vec3 water_color;
uniform float absorption;         // 1/m inside the water
uniform vec3 light_dir;           // towards the light, normalised
uniform float ior;
uniform int max_refractions;
uniform float floor_z;            // a checkered floor plane under the scene
uniform vec2 floor_min, floor_max;

const float kFresnel0 = 0.02;     // ((ior - 1) / (ior + 1))^2 for water
const float kTintOnly = 1.0e20, kNoHit = 3.0e38;

float dist(vec3 p) { return texture(field, (p - field_min) / field_size).r; }
// The grid holds 0 or 1 in an R8 (normalised) texture, nearest filtered: occupied reads 1/255.
bool occupied(vec3 p) { return texture(occupancy, (p - vol_min) / vol_size).r > 0.0; }

vec3 gradientAt(vec3 p) {
  // Central differences 1.5 voxels each side: smooths the particle-scale bumps of the surface.
  const vec3 tc = (p - field_min) / field_size;
  const vec3 e = 1.5 * texel;
  const vec3 g = vec3(texture(field, tc + vec3(e.x, 0, 0)).r - texture(field, tc - vec3(e.x, 0, 0)).r,
                      texture(field, tc + vec3(0, e.y, 0)).r - texture(field, tc - vec3(0, e.y, 0)).r,
                      texture(field, tc + vec3(0, 0, e.z)).r - texture(field, tc - vec3(0, 0, e.z)).r);
  return g / (2.0 * e * field_size);
}

vec3 sky(vec3 d) {
  const float h = clamp(d.z, -1.0, 1.0);
  vec3 c = mix(vec3(0.70, 0.80, 0.92), vec3(0.10, 0.30, 0.68), pow(max(h, 0.0), 0.5));
  c += vec3(1.0, 0.9, 0.7) * pow(max(dot(d, light_dir), 0.0), 400.0) * 4.0;  // sun
  if (h < 0.0) c = mix(vec3(0.55, 0.55, 0.52), vec3(0.20, 0.19, 0.18), min(-h * 3.0, 1.0));
  return c;
}

vec3 environment(vec3 d) {
  if (env_mode == 1) {
    const float u = atan(d.y, d.x) / 6.2831853 + 0.5;
    const float v = acos(clamp(d.z, -1.0, 1.0)) / 3.1415927;
    return texture(env_map, vec2(u, v)).rgb;
  }
  return sky(d);
}

// What a ray sees once it has left the water: the floor (a checkerboard inside the tank's
// footprint) or the environment.
vec3 background(vec3 o, vec3 d) {
  if (d.z < -1e-4) {
    const float t = (floor_z - o.z) / d.z;
    if (t > 0.0) {
      const vec2 q = o.xy + t * d.xy;
      if (all(greaterThanEqual(q, floor_min)) && all(lessThanEqual(q, floor_max))) {
        const vec2 c = floor(q / 0.1);
        const float k = mod(c.x + c.y, 2.0);
        const vec3 base = mix(vec3(0.82, 0.80, 0.74), vec3(0.42, 0.40, 0.37), k);
        return base * (0.45 + 0.55 * max(light_dir.z, 0.0));
      }
    }
  }
  return environment(d);
}

// Ray/box slab test; returns (t_near, t_far), t_near > t_far when missed.
vec2 boxHit(vec3 o, vec3 d, vec3 lo, vec3 hi) {
  const vec3 inv = 1.0 / d;
  const vec3 a = (lo - o) * inv, b = (hi - o) * inv;
  const vec3 mn = min(a, b), mx = max(a, b);
  return vec2(max(max(mn.x, mn.y), max(mn.z, 0.0)), min(min(mx.x, mx.y), mx.z));
}

void main() {
  const vec2 ndc = 2.0 * uv - 1.0;
  vec3 rd = normalize(cam_forward + ndc.x * tan_half_fov * aspect * cam_right +
                      ndc.y * tan_half_fov * cam_up);
  vec3 ro = cam_pos;
  vec2 seg = boxHit(ro, rd, vol_min, vol_min + vol_size);
  float own_exit = kNoHit;  // !bounds_exit: where the particle boxes end on the camera ray
  if (use_bounds) {
    const float te = texture(ray_enter, uv).r, tx = texture(ray_exit, uv).r;
    if (te >= tx) seg = vec2(1.0, 0.0);  // no particle box on this pixel
    else seg = vec2(max(seg.x, te - step_len), bounds_exit ? min(seg.y, tx + step_len) : seg.y);
    own_exit = tx + step_len;
  }
  float depth = kNoHit;
  vec3 acc = vec3(0.0);
  float T = 1.0;  // transmittance left for what lies behind
  bool inside = false;
  int bends = 0;
  float t = seg.x;
  float t_end = seg.y;
  for (int s = 0; s < max_steps && t <= t_end; ++s) {
    if (!bounds_exit && !inside && t > own_exit) break;  // in air past this rank's boxes
    const vec3 p = ro + t * rd;
    const float d = dist(p);
    const bool in_shell = d < iso;
    bool crossing = false;
    if (in_shell && !inside) crossing = true;
    // Leaving the surface shell: into air, unless fluid lies ahead (the water's interior).
    if (!in_shell && inside && !occupied(p + (2.0 * iso + tf_edge) * rd)) crossing = true;
    if (crossing) {
      // Refine the crossing between the previous sample and this one (bisection).
      float a = max(t - step_len, seg.x), b = t;
      for (int k = 0; k < 6; ++k) {
        const float m = 0.5 * (a + b);
        if ((dist(ro + m * rd) < iso) == in_shell) b = m; else a = m;
      }
      const vec3 hit = ro + b * rd;
      if (in_shell && depth >= kTintOnly) depth = b;  // the first crossing is on the camera ray
      vec3 n = gradientAt(hit);
      n = length(n) > 1e-6 ? normalize(n) : -rd;  // points out of the water
      const vec3 nf = in_shell ? n : -n;           // faces the incoming ray
      const float cosi = clamp(dot(-rd, nf), 0.0, 1.0);
      const float F = kFresnel0 + (1.0 - kFresnel0) * pow(1.0 - cosi, 5.0);
      if (in_shell) {
        // Entering water: Phong highlight and the reflected environment.
        const vec3 h = normalize(light_dir - rd);
        const float spec = pow(max(dot(n, h), 0.0), 120.0);
        const float diff = max(dot(n, light_dir), 0.0);
        const vec3 refl = background(hit, reflect(rd, n));
        acc += T * (F * refl + 0.9 * spec + 0.06 * diff * water_color);
        T *= 1.0 - F;
      }
      inside = in_shell;
      if (bends < max_refractions) {
        const float eta = in_shell ? 1.0 / ior : ior;
        vec3 nd = refract(rd, nf, eta);
        if (dot(nd, nd) < 1e-8) { nd = reflect(rd, nf); inside = !in_shell; }  // total reflection
        rd = normalize(nd);
        ro = hit;
        t = 0.0;
        seg.x = 0.0;
        t_end = boxHit(ro, rd, vol_min, vol_min + vol_size).y;
        own_exit = kNoHit;  // a bent ray: the camera ray's boxes say nothing
        ++bends;
      }
    }
    // Transfer function and compositing: water colour, opacity from the distance (and full
    // absorption anywhere inside the water).
    const float w = inside ? 1.0 : 1.0 - smoothstep(iso - tf_edge, iso + tf_edge, d);
    if (w > 0.0) {
      if (depth == kNoHit) depth = kTintOnly;
      const float alpha = 1.0 - exp(-absorption * w * step_len);
      acc += T * alpha * water_color;
      T *= 1.0 - alpha;
      if (T < 0.01) { T = 0.0; break; }  // early ray termination
    }
    t += step_len;
  }
  if (T > 0.0) acc += T * background(ro + max(t, 0.0) * rd, rd);
  frag = vec4(pow(clamp(acc, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
  hit_depth = depth;
}
