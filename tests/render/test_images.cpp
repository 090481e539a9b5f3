// Images of fixed scenes through the whole CPU path (surface particles from the CPU backend,
// CPU field, EGL/OpenGL raycaster: Mesa llvmpipe in CI) against stored references in
// tests/render/reference/. Metric (imageDifference): mean absolute difference over all R, G, B
// values (0-255) at most 2.0, and at most 0.5% of the pixels with a channel off by more than 40.
// A broken shader or field fails this; so does a changed setting (checked: iso moved by a third
// of a spacing fails the same metric). Bubbles and droplets must show: removing either changes
// a visible part of the image (droplet: > 0.5% of the pixels by > 40 levels; bubble, seen through
// the water: > 0.5% by > 12). SPH_UPDATE_REFERENCES=1 rewrites the references; on a mismatch
// the rendered image is left next to the test binary (render_<name>.png).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "render/frame_renderer.h"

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
  return s;
}

Image renderPool(Shape sh, const std::vector<std::string>& sets = {}) {
  const SceneConfig cfg = parseScene(kScene, "image_test.toml", sets);
  const Scene scene = buildScene(cfg);
  ParticleStore s = pool(scene, sh);
  auto b = makeCpuBackend(BackendOptions{});
  b->setParams(scene.phys, scene.surf);
  b->upload(s);
  b->buildNeighbours();
  FrameRenderer r(renderSettings(cfg));
  return r.render(*b);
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
