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
// Empty-space skipping (skip_empty; off only to compare, RenderSettings::skip_empty) leaves out
// only samples that would change nothing, and a skip adds step_len to t once per sample left
// out, so every sample taken lies on the very bits of t the fixed step reaches: the frame is the
// fixed step's (byte for byte on Mesa llvmpipe). Two skip grids (shaders/skip_grid.comp.glsl,
// built before each frame) hold per cell the Chebyshev distance, in cells, to the nearest cell
// that may matter: field_skip to one where the filtered field could read iso + tf_edge or less
// (in air a sample above that takes no colour, the transfer function being 0, and crosses no
// surface); occ_skip to one where the occupancy could read empty (inside the water a sample
// whose look-ahead point reads occupied crosses nothing and only absorbs). A ray in air leaves
// out the samples in the box of free cells around its cell, a ray inside the water those whose
// look-ahead points lie in such a box, absorbing their steps one by one without a texture read
// (early termination at the same sample); no skip goes past where the loop ends (t_end,
// own_exit, max_steps). Sphere tracing on the field itself would not pay: it holds distances
// only up to render.radius (2.5 spacings) and a filtered value may be a voxel diagonal off,
// which leaves no safe step beyond iso + tf_edge (1.9 spacings).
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
uniform bool skip_empty;
uniform usampler3D field_skip;     // skip grids (cells): 0 where a sample may matter, see above
uniform usampler3D occ_skip;
uniform ivec3 field_skip_dims, occ_skip_dims;
uniform vec3 field_skip_cell, occ_skip_cell;  // a skip cell's edge (m)
uniform bool count_samples;
// Samples per frame (Raycaster::RaySamples), 64-bit counters as (low, high) pairs: rays that
// took a sample, samples that read the field, skips, fixed-step samples covered.
layout(std430, binding = 0) buffer SampleCounts { uint counts[8]; };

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

// How far (m) the ray o + t d, t >= 0, stays inside the box of free cells around o's cell: the
// cells within k - 1 of it, k read from the skip grid (box faces on the grid's edge reach
// beyond it: a point outside reads the edge voxels). Where o's cell may matter (k = 0),
// -1 - how far the ray stays in that cell (no use looking again before).
float skipReach(usampler3D grid, ivec3 dims, vec3 origin, vec3 cell, vec3 o, vec3 d) {
  const ivec3 m = clamp(ivec3(floor((o - origin) / cell)), ivec3(0), dims - 1);
  const int k = int(texelFetch(grid, m, 0).r);
  const ivec3 a = m - max(k - 1, 0), b = m + max(k, 1);
  const vec3 lo = mix(origin + vec3(a) * cell, vec3(-1e6), lessThanEqual(a, ivec3(0)));
  const vec3 hi = mix(origin + vec3(b) * cell, vec3(1e6), greaterThanEqual(b, dims));
  // No zero components (0 * inf would be NaN); a direction that small does not move anyway.
  const vec3 inv = 1.0 / mix(d, vec3(1e-20), lessThan(abs(d), vec3(1e-20)));
  const vec3 far_t = max((lo - o) * inv, (hi - o) * inv);
  const float reach = max(min(min(far_t.x, far_t.y), far_t.z), 0.0);
  return k > 0 ? reach : -1.0 - reach;
}

// One step of the transfer function's opacity w: water colour in front to back; true when the
// ray is opaque (early ray termination, T set to 0).
bool absorb(float w, inout vec3 acc, inout float T) {
  const float alpha = 1.0 - exp(-absorption * w * step_len);
  acc += T * alpha * water_color;
  T *= 1.0 - alpha;
  if (T < 0.01) { T = 0.0; return true; }
  return false;
}

void addCount(int i, uint v) {
  const uint old = atomicAdd(counts[2 * i], v);
  if (old + v < old) atomicAdd(counts[2 * i + 1], 1u);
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
  const float look_ahead = 2.0 * iso + tf_edge;  // where a ray leaving the shell looks for fluid
  uint n_samples = 0u, n_skips = 0u, n_steps = 0u;
  float look_from = -1.0;  // no skip before t reaches this: the cell there may matter
  for (int s = 0; s < max_steps && t <= t_end; ++s) {
    if (!bounds_exit && !inside && t > own_exit) break;  // in air past this rank's boxes
    const vec3 p = ro + t * rd;
    int k = 0;  // > 0: this sample and the next k - 1 are skipped
    if (skip_empty && t >= look_from) {
      const float reach =
          inside ? skipReach(occ_skip, occ_skip_dims, vol_min, occ_skip_cell, p + look_ahead * rd,
                             rd)
                 : skipReach(field_skip, field_skip_dims, field_min, field_skip_cell, p, rd);
      if (reach < 0.0) look_from = t + (-1.0 - reach);
      else {
        // The samples within reach change nothing but the absorption inside the water, nor do
        // any past where the loop ends (t_end, own_exit, max_steps): skip them all.
        const float t_stop = (!bounds_exit && !inside) ? min(t_end, own_exit) : t_end;
        const float n = min(min(floor(reach / step_len), floor((t_stop - t) / step_len)) + 1.0,
                            float(max_steps - s));
        k = max(int(n), 1);
        ++n_skips;
      }
    }
    if (k > 0) {
      if (inside) {
        // Their absorption, one step at a time as below (the same bits, early termination at
        // the same sample); no texture reads.
        if (depth == kNoHit) depth = kTintOnly;
        bool opaque = false;
        for (int j = 0; j < k && !opaque; ++j) opaque = absorb(1.0, acc, T);
        if (opaque) break;
      }
    } else {
      k = 1;
      ++n_samples;
      const float d = dist(p);
      const bool in_shell = d < iso;
      bool crossing = false;
      if (in_shell && !inside) crossing = true;
      // Leaving the surface shell: into air, unless fluid lies ahead (the water's interior).
      if (!in_shell && inside && !occupied(p + look_ahead * rd)) crossing = true;
      if (crossing) {
        look_from = -1.0;  // inside and out swap, the ray may turn: look again at once
        // Refine the crossing between the previous sample and this one (bisection).
        float a = max(t - step_len, seg.x), b = t;
        for (int q = 0; q < 6; ++q) {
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
        if (absorb(w, acc, T)) break;
      }
    }
    n_steps += uint(k);
    s += k - 1;
    // k steps added one at a time: a skip lands on the very bits of t that the fixed step
    // reaches (ALU only, cheap beside the texture reads it saves).
    for (int j = 0; j < k; ++j) t += step_len;
  }
  if (count_samples && n_steps > 0u) {
    addCount(0, 1u);
    addCount(1, n_samples);
    addCount(2, n_skips);
    addCount(3, n_steps);
  }
  if (T > 0.0) acc += T * background(ro + max(t, 0.0) * rd, rd);
  frag = vec4(pow(clamp(acc, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
  hit_depth = depth;
}
