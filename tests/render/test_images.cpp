// Images of fixed scenes through the whole CPU path (surface particles from the CPU backend,
// CPU field, EGL/OpenGL raycaster: Mesa llvmpipe in CI) against stored references in
// tests/render/reference/. Metric (imageDifference): mean absolute difference over all R, G, B
// values (0-255) at most 2.0, and at most 0.5% of the pixels with a channel off by more than 40.
// A broken shader or field fails this; so does a changed setting (checked: iso moved by a third
// of a spacing fails the same metric). Bubbles and droplets must show: removing either changes
// a visible part of the image (droplet: > 0.5% of the pixels by > 40 levels; bubble, seen through
// the water: > 0.5% by > 12). SPH_UPDATE_REFERENCES=1 rewrites the references; on a mismatch
// the rendered image is left next to the test binary (render_<name>.png).
// Empty-space skipping (raycast.frag.glsl) leaves out only samples that change nothing: the
// frames with it are the fixed step's byte for byte on Mesa llvmpipe (other drivers may round
// the two code paths' absorption differently in the last bits), and a lone drop or a thin sheet
// in the open, far from the pool, covers the same pixels with and without it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "render/distance_field.h"
#include "render/frame_renderer.h"
#include "render/scalable_compositor.h"

using namespace sph;

namespace {

const char* kScene = R"(
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.5, 0.4, 0.4]
[particles]
spacing = 0.01
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.3, 0.14]
[container]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.3, 0.35]
[render]
width = 240
height = 160
camera_position = [0.75, -0.45, 0.42]
camera_target = [0.2, 0.15, 0.08]
field_resolution = 96
)";

struct Shape {
  bool bubble = true, droplet = true;
  bool lone_drop = false;  // one particle in the open, between the camera and the pool
  bool sheet = false;      // one layer of particles, 0.18 x 0.18 m, seen at a grazing angle
};

// A pool 0.4 x 0.3 x 0.14 m on a 0.01 m lattice with a spherical bubble (r = 0.045 m) inside
// and a droplet (r = 0.03 m) above it.
ParticleStore pool(const Scene& scene, Shape sh) {
  ParticleStore s;
  const float dx = 0.01f, m = float(scene.fluid_mass);
  auto in = [](float x, float y, float z, float cx, float cy, float cz, float r) {
    return (x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz) <= r * r;
  };
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 40; ++i) {
        const float x = (i + 0.5f) * dx, y = (j + 0.5f) * dx, z = (k + 0.5f) * dx;
        const bool water = j < 30 && z < 0.14f && !(sh.bubble && in(x, y, z, 0.2f, 0.15f, 0.07f, 0.045f));
        const bool drop = sh.droplet && in(x, y, z, 0.27f, 0.12f, 0.24f, 0.03f);
        if (water || drop) s.push(x, y, z, 0, 0, 0, m, kFluid);
      }
  // The camera looks down at about 25 degrees: the sheet (z = 0.3 m, above the container's
  // corner) is seen at a grazing angle, the drop 0.35 m in front of the camera.
  if (sh.lone_drop) s.push(0.45f, 0.0f, 0.3f, 0, 0, 0, m, kFluid);
  if (sh.sheet)
    for (int j = 0; j < 18; ++j)
      for (int i = 0; i < 18; ++i)
        s.push(0.305f + i * dx, -0.085f + j * dx, 0.3f, 0, 0, 0, m, kFluid);
  return s;
}

Image renderPool(Shape sh, const std::vector<std::string>& sets = {}, bool skip_empty = true) {
  const SceneConfig cfg = parseScene(kScene, "image_test.toml", sets);
  const Scene scene = buildScene(cfg);
  ParticleStore s = pool(scene, sh);
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(scene.phys, scene.surf);
  b->upload(s);
  b->buildNeighbours();
  RenderSettings rs = renderSettings(cfg);
  rs.skip_empty = skip_empty;
  FrameRenderer r(rs);
  return r.render(*b);
}

bool llvmpipe() {
  const SceneConfig cfg = parseScene(kScene, "image_test.toml", {});
  FrameRenderer r(renderSettings(cfg));
  return r.description().find("llvmpipe") != std::string::npos;
}

// Pixels where a and b differ in any channel.
std::vector<bool> changed(const Image& a, const Image& b) {
  std::vector<bool> m(std::size_t(a.width) * a.height);
  for (std::size_t p = 0; p < m.size(); ++p)
    for (int c = 0; c < 3; ++c) m[p] = m[p] || a.rgba[4 * p + c] != b.rgba[4 * p + c];
  return m;
}

struct Diff {
  double mean_abs = 0;      // mean |a - b| over R, G, B values
  double frac_large = 0;    // fraction of pixels with a channel off by more than `large`
};

Diff imageDifference(const Image& a, const Image& b, int large_at = 40) {
  Diff d;
  if (a.width != b.width || a.height != b.height) return Diff{255, 1};
  const std::size_t n = std::size_t(a.width) * a.height;
  long large = 0;
  double sum = 0;
  for (std::size_t p = 0; p < n; ++p) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) {
      const int e = std::abs(int(a.rgba[4 * p + c]) - int(b.rgba[4 * p + c]));
      sum += e;
      worst = std::max(worst, e);
    }
    large += worst > large_at;
  }
  d.mean_abs = sum / double(3 * n);
  d.frac_large = double(large) / double(n);
  return d;
}

bool withinTolerance(const Diff& d) { return d.mean_abs <= 2.0 && d.frac_large <= 0.005; }

void compareToReference(const std::string& name, const Image& img) {
  const std::string ref = std::string(SPH_SOURCE_DIR) + "/tests/render/reference/" + name + ".png";
  const char* update = std::getenv("SPH_UPDATE_REFERENCES");
  if (update && std::string(update) == "1") {
    writePng(ref, img);
    GTEST_SKIP() << "reference " << ref << " rewritten";
  }
  ASSERT_TRUE(std::filesystem::exists(ref)) << "missing reference " << ref
                                            << " (run with SPH_UPDATE_REFERENCES=1)";
  const Diff d = imageDifference(img, readPng(ref));
  std::printf("    %s: mean |diff| %.3f, %.3f%% pixels off by > 40\n", name.c_str(), d.mean_abs,
              100.0 * d.frac_large);
  if (!withinTolerance(d)) writePng("render_" + name + ".png", img);
  EXPECT_TRUE(withinTolerance(d)) << name << ": mean |diff| " << d.mean_abs << ", "
                                  << 100.0 * d.frac_large << "% pixels off by > 40";
}

}  // namespace

TEST(RenderImages, PoolWithBubbleAndDroplet) { compareToReference("pool", renderPool({})); }

TEST(RenderImages, VolumeBoundsDomainFieldNoRefraction) {
  compareToReference("pool_volume", renderPool({}, {"render.ray_bounds=\"volume\"",
                                                   "render.field_bounds=\"domain\"",
                                                   "render.refractions=0"}));
}

TEST(RenderImages, MetricCatchesAChangedSetting) {
  const Image a = renderPool({});
  const Image b = renderPool({}, {"render.iso=1.2"});
  const Diff d = imageDifference(a, b);
  EXPECT_FALSE(withinTolerance(d)) << "mean |diff| " << d.mean_abs;
  // The image is not flat: water, floor and sky differ.
  const Diff self = imageDifference(a, a);
  EXPECT_EQ(self.mean_abs, 0.0);
}

TEST(RenderImages, BubbleAndDropletShow) {
  const Image all = renderPool({}), without_drop = renderPool({true, false}),
              without_bubble = renderPool({false, true});
  // The bubble is seen through 2.5 cm of water and the surface: a fainter change (> 12 levels).
  const Diff no_drop = imageDifference(all, without_drop);
  const Diff no_bubble = imageDifference(all, without_bubble, 12);
  if (no_drop.frac_large <= 0.01 || no_bubble.frac_large <= 0.005) {
    writePng("render_pool_all.png", all);
    writePng("render_pool_no_drop.png", without_drop);
    writePng("render_pool_no_bubble.png", without_bubble);
  }
  std::printf("    without droplet: %.2f%% pixels change by > 40; without bubble: %.2f%% by > 12\n",
              100 * no_drop.frac_large, 100 * no_bubble.frac_large);
  EXPECT_GT(no_drop.frac_large, 0.005);
  EXPECT_GT(no_bubble.frac_large, 0.005);
}

// Scalable compositing's raycast (scalable_compositor.h) of one rank holding every surface
// particle: the field's sub-box, rays that go on to the volume's exit while inside the water,
// the depth attachment. Its colour is the exact frame's byte for byte, with refraction too;
// the hit depth is a camera distance where water is hit and "no hit" on the open sky.
TEST(RenderImages, ScalableRaycastOfTheWholeSurfaceIsTheExactFrame) {
  for (const char* refr : {"render.refractions=2", "render.refractions=0"}) {
    const SceneConfig cfg = parseScene(kScene, "image_test.toml", {refr});
    const Scene scene = buildScene(cfg);
    ParticleStore s = pool(scene, {});
    auto b = makeCpuBackend(BackendOptions{});
    b->setParams(scene.phys, scene.surf);
    b->upload(s);
    b->buildNeighbours();
    const std::vector<uint32_t> surface = b->surfaceParticles();
    ParticleStore host;
    b->download(host);
    const RenderSettings rs = renderSettings(cfg);
    FrameRenderer exact(rs);
    const Image want = exact.renderHost(host, surface);

    float lo[3], hi[3], cell[3];
    int od[3], begin[3];
    surfaceBounds(host.x.data(), host.y.data(), host.z.data(), surface.data(), surface.size(),
                  rs.field.r, lo, hi);
    const FieldGrid g = frameGrid(rs, lo, hi);
    const std::vector<float> field = computeDistanceField(g, host.x.data(), host.y.data(),
                                                          host.z.data(), surface.data(),
                                                          surface.size());
    occupancyGrid(rs, g, cell, od);
    const std::vector<uint8_t> occ = hostOccupancy(host, g, cell, od);
    const std::vector<float> pts = surfacePoints(host, surface);
    const FieldGrid sub = fieldSubBox(g, field, begin);
    // Everything outside the sub-box is "no surface".
    for (int k = 0; k < g.dims[2]; ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i) {
          const bool in = i >= begin[0] && i < begin[0] + sub.dims[0] && j >= begin[1] &&
                          j < begin[1] + sub.dims[1] && k >= begin[2] && k < begin[2] + sub.dims[2];
          if (!in) {
            ASSERT_EQ(field[std::size_t(fieldIndex(g, i, j, k))], g.far_value);
          }
        }
    EXPECT_LT(sub.dims[0] * sub.dims[1] * sub.dims[2], g.dims[0] * g.dims[1] * g.dims[2]);
    const std::vector<float> sub_field = cropField(g, field, sub, begin);
    FrameRenderer scalable(rs, -1, true);
    std::vector<float> depth, whole_depth;
    const Image whole = scalable.raycastDepth(g, g, od, field.data(), occ.data(), pts.data(),
                                              surface.size(), whole_depth);
    EXPECT_EQ(whole.rgba, want.rgba) << refr << ", the field over the whole grid";
    const Image got = scalable.raycastDepth(g, sub, od, sub_field.data(), occ.data(), pts.data(),
                                            surface.size(), depth);
    // The sub-box's texture coordinates round differently in the last bits: straight rays
    // still give the same bytes, refracted ones (which amplify a normal's last bits) nearly.
    if (std::string(refr) == "render.refractions=0") {
      EXPECT_EQ(got.rgba, want.rgba) << refr << ", the field's sub-box";
    } else {
      const Diff d = imageDifference(got, want);
      std::printf("    sub-box with refraction: mean |diff| %.4f, %.3f%% pixels off by > 40\n",
                  d.mean_abs, 100.0 * d.frac_large);
      EXPECT_LT(d.mean_abs, 0.1);
    }
    ASSERT_EQ(depth.size(), std::size_t(got.width) * std::size_t(got.height));
    std::size_t hits = 0, none = 0;
    for (float d : depth) {
      if (d < 1e19f) {
        ++hits;
        EXPECT_GT(d, 0.3f);  // the camera stands about 0.7 m from the pool
        EXPECT_LT(d, 2.0f);
      }
      if (d > 1e38f) ++none;
    }
    EXPECT_GT(hits, depth.size() / 10) << refr;
    EXPECT_GT(none, depth.size() / 10) << refr;
    EXPECT_EQ(depth[0], 3.0e38f) << "the top-left pixel sees the sky";
  }
}

// Empty-space skipping against the fixed step on the same scenes: the whole frame, with particle
// and volume ray bounds, fluid and domain fields, with and without refraction.
TEST(RenderImages, SkippingGivesTheFixedStepFrame) {
  const bool exact = llvmpipe();
  const std::vector<std::vector<std::string>> cases = {
      {},
      {"render.ray_bounds=\"volume\"", "render.field_bounds=\"domain\"", "render.refractions=0"},
      {"render.ray_bounds=\"volume\"", "render.field_bounds=\"domain\"",
       "render.field_resolution=40"},
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Image skip = renderPool({}, cases[c], true), fixed = renderPool({}, cases[c], false);
    const Diff d = imageDifference(skip, fixed, 0);
    std::printf("    case %zu: mean |diff| %.4f, %.3f%% pixels differ\n", c, d.mean_abs,
                100.0 * d.frac_large);
    if (exact) EXPECT_EQ(skip.rgba, fixed.rgba) << "case " << c;
    else EXPECT_LT(d.frac_large, 0.001) << "case " << c;
  }
}

// A lone drop (one particle: a sphere of iso = 1.5 spacings) and a one-particle-thin sheet seen
// at a grazing angle, in the open between the camera and the pool: with volume ray bounds a ray
// crosses 0.3 m of empty field before reaching them, and a coarse domain field (1.5 cm voxels)
// leaves the drop only a few voxels below iso. Skipping must not step over them: the pixels
// they change are those the fixed step's frame changes, and there are some.
TEST(RenderImages, SkippingKeepsALoneDropAndAThinSheet) {
  // Domain fields: the grid does not move when the drop or the sheet is added.
  const std::vector<std::vector<std::string>> modes = {
      {"render.field_bounds=\"domain\""},
      {"render.ray_bounds=\"volume\"", "render.field_bounds=\"domain\"",
       "render.field_resolution=40"},
  };
  for (std::size_t mode = 0; mode < modes.size(); ++mode) {
    const Image without = renderPool({}, modes[mode], false);
    for (int f = 0; f < 2; ++f) {
      Shape sh;
      (f == 0 ? sh.lone_drop : sh.sheet) = true;
      const std::vector<bool> want = changed(renderPool(sh, modes[mode], false), without);
      const std::vector<bool> got = changed(renderPool(sh, modes[mode], true), without);
      const long n_want = std::count(want.begin(), want.end(), true);
      long n_got = 0, same = 0;
      for (std::size_t p = 0; p < want.size(); ++p) {
        n_got += got[p];
        same += got[p] && want[p];
      }
      std::printf("    mode %zu, %s: %ld pixels changed with the fixed step, %ld with skipping, "
                  "%ld of them the same\n", mode, f == 0 ? "lone drop" : "sheet", n_want, n_got,
                  same);
      EXPECT_GT(n_want, f == 0 ? 20 : 500) << "the feature must show at all";
      EXPECT_EQ(n_got, n_want) << "mode " << mode << ", feature " << f;
      EXPECT_EQ(same, n_want) << "mode " << mode << ", feature " << f;
    }
  }
}
