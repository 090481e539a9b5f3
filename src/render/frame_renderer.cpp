#include "render/frame_renderer.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "render/distance_field.h"
#include "render/egl_context.h"
#include "render/gpu_field.h"
#include "render/raycaster.h"

namespace sph {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

#ifndef SPH_RENDER_CUDA
// Without CUDA a GpuField is never made (its constructor is not built); the unique_ptr member
// still needs the destructor's symbol.
GpuField::~GpuField() = default;
#endif

std::string frameName(long long step) { return fmt::format("frame_{:06d}.png", step); }

FrameRenderer::FrameRenderer(const RenderSettings& s, int cuda_device, bool depth_output)
    : m_s(s) {
#ifndef SPH_RENDER_CUDA
  cuda_device = -1;
#endif
  m_ctx = std::make_unique<EglContext>(cuda_device);
  m_rc = std::make_unique<Raycaster>(m_s, depth_output);
#ifdef SPH_RENDER_CUDA
  if (cuda_device >= 0) m_gpu = std::make_unique<GpuField>(cuda_device);
#endif
}

FrameRenderer::~FrameRenderer() {
  m_gpu.reset();  // unregisters the interop resources while the context is alive
  m_rc.reset();
  m_ctx.reset();
}

const std::string& FrameRenderer::description() const { return m_ctx->description(); }

void FrameRenderer::countSamples(bool on) { m_rc->countSamples(on); }

Image FrameRenderer::timedRaycast(std::vector<float>* depth) {
  const auto t0 = Clock::now();
  Image img = m_rc->render(depth);
  m_t.raycast_ms = msSince(t0);
  m_t.parts = m_rc->parts();
  m_t.samples = m_rc->samples();
  return img;
}

FieldGrid frameGrid(const RenderSettings& s, const float lo[3], const float hi[3]) {
  const FieldSettings& fs = s.field;
  FieldGrid g;
  if (fs.domain_bounds) {
    g = makeFieldGrid(s.domain_min, s.domain_max, fs);
  } else {
    float l[3], h[3];
    for (int a = 0; a < 3; ++a) {
      // An empty surface still gets a small valid box.
      l[a] = lo[a];
      h[a] = std::max(hi[a], lo[a] + 4.0f * fs.r);
    }
    g = makeFieldGrid(l, h, fs);
  }
  // r_min: the central differences' reach (1.5 voxels) below the fully opaque distance.
  const float voxel = std::max({g.voxel[0], g.voxel[1], g.voxel[2]});
  g.r_min = std::max(0.0f, fs.r_min - 1.5f * voxel);
  return g;
}

void occupancyGrid(const RenderSettings& s, const FieldGrid& g, float cell[3], int dims[3]) {
  for (int a = 0; a < 3; ++a) {
    const float size = g.voxel[a] * float(g.dims[a]);
    dims[a] = std::clamp(int(std::ceil(size / s.occupancy_cell)), 1, g.dims[a]);
    cell[a] = size / float(dims[a]);
  }
}

std::vector<uint8_t> hostOccupancy(const ParticleStore& s, const FieldGrid& g,
                                   const float cell[3], const int od[3]) {
  const std::size_t n_occ = std::size_t(od[0]) * std::size_t(od[1]) * std::size_t(od[2]);
  std::vector<uint8_t> occ(n_occ, 0);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.kind[i] != kFluid) continue;
    const float c[3] = {s.x[i], s.y[i], s.z[i]};
    int ijk[3];
    bool in = true;
    for (int a = 0; a < 3 && in; ++a) {
      const float t = (c[a] - g.origin[a]) / cell[a];
      in = t >= 0.0f && t < float(od[a]);
      ijk[a] = in ? int(t) : 0;
    }
    if (in) occ[ijk[0] + std::size_t(od[0]) * (ijk[1] + std::size_t(od[1]) * ijk[2])] = 1;
  }
  return occ;
}

std::vector<float> surfacePoints(const ParticleStore& s, const std::vector<uint32_t>& surface) {
  std::vector<float> pts(3 * surface.size());
  for (std::size_t k = 0; k < surface.size(); ++k) {
    pts[3 * k] = s.x[surface[k]];
    pts[3 * k + 1] = s.y[surface[k]];
    pts[3 * k + 2] = s.z[surface[k]];
  }
  return pts;
}

Image FrameRenderer::render(Backend& b) {
#ifdef SPH_RENDER_CUDA
  Backend::DeviceSurface ds;
  auto t_extract = Clock::now();
  if (m_gpu && b.deviceSurface(ds)) {
    m_t = FrameTimes{};
    m_t.extract_ms = msSince(t_extract);  // deviceSurface() waited for the count
    auto t0 = Clock::now();
    m_t.surface_particles = ds.count;
    t0 = Clock::now();
    float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    if (!m_s.field.domain_bounds)
      m_gpu->surfaceBounds(ds.pos, ds.indices, ds.count, m_s.field.r, lo, hi);
    const FieldGrid g = frameGrid(m_s, lo, hi);
    float cell[3];
    int od[3];
    occupancyGrid(m_s, g, cell, od);
    m_gpu->computeField(g, ds.pos, ds.indices, ds.count);
    m_gpu->computeOccupancy(ds.pos, ds.vel, ds.n, g.origin, cell, od);
    m_gpu->gatherPoints(ds.pos, ds.indices, ds.count);
    const bool tex_new = m_rc->setVolume(g, od);
    const bool vbo_new = m_rc->reservePoints(ds.count);
    if (tex_new || !m_registered) m_gpu->registerTextures(m_rc->fieldTexture(), m_rc->occupancyTexture());
    if (vbo_new || !m_registered) m_gpu->registerPointBuffer(m_rc->pointBuffer());
    m_registered = true;
    m_gpu->copyToGl(ds.count);
    m_gpu->synchronize();
    m_rc->setPointCount(ds.count);
    std::copy(g.dims, g.dims + 3, m_t.field_dims);
    m_t.field_ms = msSince(t0);
    return timedRaycast();
  }
#endif
  auto t0 = Clock::now();
  const std::vector<uint32_t> surface = b.surfaceParticles();
  b.download(m_host);
  const double extract = msSince(t0);
  Image img = renderHost(m_host, surface);
  m_t.extract_ms = extract;
  return img;
}

Image FrameRenderer::renderHost(const ParticleStore& s, const std::vector<uint32_t>& surface) {
  m_t = FrameTimes{};
  m_t.surface_particles = surface.size();
  auto t0 = Clock::now();
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  if (!m_s.field.domain_bounds)
    surfaceBounds(s.x.data(), s.y.data(), s.z.data(), surface.data(), surface.size(), m_s.field.r,
                  lo, hi);
  const FieldGrid g = frameGrid(m_s, lo, hi);
  const std::vector<float> field =
      computeDistanceField(g, s.x.data(), s.y.data(), s.z.data(), surface.data(), surface.size());
  float cell[3];
  int od[3];
  occupancyGrid(m_s, g, cell, od);
  const std::vector<uint8_t> occ = hostOccupancy(s, g, cell, od);
  const std::vector<float> pts = surfacePoints(s, surface);
  const double prepare_ms = msSince(t0);
  Image img = raycastHost(g, od, field.data(), occ.data(), pts.data(), surface.size());
  m_t.field_ms += prepare_ms;  // raycastHost() timed the uploads as the field's
  return img;
}

Image FrameRenderer::raycastHost(const FieldGrid& g, const int occ_dims[3], const float* field,
                                 const uint8_t* occ, const float* points, std::size_t n_points) {
  auto t0 = Clock::now();
  m_rc->setVolume(g, occ_dims);
  m_rc->uploadField(field);
  m_rc->uploadOccupancy(occ);
  m_rc->uploadPoints(points, n_points);
  std::copy(g.dims, g.dims + 3, m_t.field_dims);
  m_t.field_ms = msSince(t0);
  return timedRaycast();
}

Image FrameRenderer::raycastDepth(const FieldGrid& g, const FieldGrid& field_box,
                                  const int occ_dims[3], const float* field, const uint8_t* occ,
                                  const float* points, std::size_t n_points,
                                  std::vector<float>& depth) {
  auto t0 = Clock::now();
  m_rc->setVolume(g, field_box, occ_dims);
  m_rc->uploadField(field);
  m_rc->uploadOccupancy(occ);
  m_rc->uploadPoints(points, n_points);
  std::copy(field_box.dims, field_box.dims + 3, m_t.field_dims);
  m_t.field_ms = msSince(t0);
  return timedRaycast(&depth);
}

}  // namespace sph
