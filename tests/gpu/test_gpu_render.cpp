// GPU rendering path against the CPU path. Without a usable GPU every test skips, unless
// SPH_REQUIRE_GPU=1, in which case they fail.
//  - the CUDA distance field equals the CPU field bit for bit (same per-voxel math, compiled with
//    -fmad=false; min() is order independent), fluid and domain bounds;
//  - a frame through the GPU path (CUDA backend surface, CUDA field and occupancy, CUDA-OpenGL
//    interop into an EGL context on the CUDA device) matches the CPU path's frame of the same
//    particles within the image tolerance of tests/render/test_images.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "backend/backend.h"
#include "core/config.h"
#include "core/scene.h"
#include "render/distance_field.h"
#include "render/frame_renderer.h"
#include "render/gpu_field.h"
#include "need_gpu.h"

using namespace sph;

namespace {

void fieldCase(bool domain, int res, int n) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> x, y, z;
  std::vector<uint32_t> idx;
  for (int i = 0; i < n; ++i) {
    x.push_back(1.6f * u(rng));
    y.push_back(0.6f * u(rng));
    z.push_back(0.8f * u(rng) * u(rng));
    if (i % 4 != 0) idx.push_back(uint32_t(i));
  }
  FieldSettings fs;
  fs.resolution = res;
  fs.domain_bounds = domain;
  fs.r = 0.05f;
  fs.r_min = 0.02f;
  float lo[3] = {-0.2f, -0.2f, -0.2f}, hi[3] = {1.8f, 0.8f, 1.2f};
  if (!domain) surfaceBounds(x.data(), y.data(), z.data(), idx.data(), idx.size(), fs.r, lo, hi);
  const FieldGrid g = makeFieldGrid(lo, hi, fs);
  const std::vector<float> cpu = computeDistanceField(g, x.data(), y.data(), z.data(), idx.data(), idx.size());
  GpuField gf(0);
  gf.computeFieldFromHost(g, x.data(), y.data(), z.data(), idx.data(), idx.size());
  const std::vector<float> gpu = gf.downloadField();
  ASSERT_EQ(cpu.size(), gpu.size());
  std::size_t differ = 0, written = 0;
  for (std::size_t v = 0; v < cpu.size(); ++v) {
    differ += cpu[v] != gpu[v];
    written += cpu[v] != g.far_value;
  }
  std::printf("    %dx%dx%d voxels, %zu surface particles: %zu written, %zu differ\n", g.dims[0],
              g.dims[1], g.dims[2], idx.size(), written, differ);
  EXPECT_GT(written, cpu.size() / 20);
  EXPECT_EQ(differ, 0u);
}

}  // namespace

TEST(GpuRender, FieldEqualsCpuFluidBounds) {
  SPH_NEED_GPU();
  fieldCase(false, 128, 20000);
}

TEST(GpuRender, FieldEqualsCpuDomainBounds) {
  SPH_NEED_GPU();
  fieldCase(true, 96, 8000);
}

TEST(GpuRender, InteropFrameMatchesCpuPath) {
  SPH_NEED_GPU();
  const char* text = R"(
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
width = 320
height = 200
camera_position = [0.75, -0.45, 0.42]
camera_target = [0.2, 0.15, 0.08]
field_resolution = 96
)";
  const SceneConfig cfg = parseScene(text, "gpu_render_test.toml");
  const Scene scene = buildScene(cfg);
  ParticleStore s;
  for (std::size_t i = 0; i < scene.particles.size(); ++i)
    if (scene.particles.kind[i] == kFluid)
      s.push(scene.particles.x[i], scene.particles.y[i], scene.particles.z[i], 0, 0, 0,
             scene.particles.mass[i], kFluid);
  for (int k = 0; k < 400; ++k) {  // a droplet
    const float a = 0.01f * float(k % 7), b = 0.01f * float((k / 7) % 7), c = 0.01f * float(k / 49);
    if ((a - 0.03f) * (a - 0.03f) + (b - 0.03f) * (b - 0.03f) + (c - 0.03f) * (c - 0.03f) < 0.0009f)
      s.push(0.25f + a, 0.1f + b, 0.22f + c, 0, 0, 0, float(scene.fluid_mass), kFluid);
  }
  Image img_gpu, img_cpu;
  std::size_t n_gpu = 0, n_cpu = 0;
  {
    BackendOptions opt;
    opt.gpu_debug = true;
    std::string why;
    auto g = makeCudaBackend(opt, &why);
    ASSERT_TRUE(g) << why;
    g->setParams(scene.phys, scene.surf);
    g->upload(s);
    g->buildNeighbours();
    FrameRenderer r(renderSettings(cfg), 0);
    ASSERT_TRUE(r.gpuPath());
    std::printf("    GPU path: %s\n", r.description().c_str());
    img_gpu = r.render(*g);
    n_gpu = r.times().surface_particles;
  }
  {
    auto c = makeCpuBackend(BackendOptions{});
    c->setParams(scene.phys, scene.surf);
    c->upload(s);
    c->buildNeighbours();
    FrameRenderer r(renderSettings(cfg), -1);
    std::printf("    CPU path: %s\n", r.description().c_str());
    img_cpu = r.render(*c);
    n_cpu = r.times().surface_particles;
  }
  EXPECT_EQ(n_gpu, n_cpu);
  writePng("gpu_render_gpu.png", img_gpu);
  writePng("gpu_render_cpu.png", img_cpu);
  ASSERT_EQ(img_gpu.rgba.size(), img_cpu.rgba.size());
  double sum = 0;
  long large = 0;
  const std::size_t n = std::size_t(img_gpu.width) * img_gpu.height;
  for (std::size_t p = 0; p < n; ++p) {
    int worst = 0;
    for (int ch = 0; ch < 3; ++ch) {
      const int e = std::abs(int(img_gpu.rgba[4 * p + ch]) - int(img_cpu.rgba[4 * p + ch]));
      sum += e;
      worst = std::max(worst, e);
    }
    large += worst > 40;
  }
  const double mean = sum / double(3 * n), frac = double(large) / double(n);
  std::printf("    GPU vs CPU frame: mean |diff| %.3f, %.3f%% pixels off by > 40\n", mean, 100 * frac);
  EXPECT_LE(mean, 2.0);
  EXPECT_LE(frac, 0.005);
}
