#include "render/scalable_compositor.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/mpi_check.h"
#include "render/distance_field.h"
#include "render/gpu_field.h"

namespace sph {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

FieldGrid fieldSubBox(const FieldGrid& g, const std::vector<float>& field, int begin[3]) {
  int lo[3] = {INT_MAX, INT_MAX, INT_MAX}, hi[3] = {-1, -1, -1};
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j) {
      const float* row = field.data() + fieldIndex(g, 0, j, k);
      int first = -1, last = -1;
      for (int i = 0; i < g.dims[0]; ++i)
        if (row[i] < g.far_value) {
          if (first < 0) first = i;
          last = i;
        }
      if (first < 0) continue;
      lo[0] = std::min(lo[0], first), hi[0] = std::max(hi[0], last);
      lo[1] = std::min(lo[1], j), hi[1] = std::max(hi[1], j);
      lo[2] = std::min(lo[2], k), hi[2] = std::max(hi[2], k);
    }
  FieldGrid box = g;
  for (int a = 0; a < 3; ++a) {
    if (hi[0] < 0) {
      begin[a] = 0;
      box.dims[a] = 1;
    } else {
      begin[a] = std::max(lo[a] - 1, 0);
      box.dims[a] = std::min(hi[a] + 1, g.dims[a] - 1) - begin[a] + 1;
    }
    box.origin[a] = g.origin[a] + float(begin[a]) * g.voxel[a];
  }
  return box;
}

std::vector<float> cropField(const FieldGrid& g, const std::vector<float>& field,
                             const FieldGrid& box, const int begin[3]) {
  std::vector<float> out(std::size_t(box.dims[0]) * std::size_t(box.dims[1]) *
                         std::size_t(box.dims[2]));
  std::size_t o = 0;
  for (int k = 0; k < box.dims[2]; ++k)
    for (int j = 0; j < box.dims[1]; ++j) {
      const float* row = field.data() + fieldIndex(g, begin[0], begin[1] + j, begin[2] + k);
      std::copy_n(row, box.dims[0], out.data() + o);
      o += std::size_t(box.dims[0]);
    }
  return out;
}

ScalableCompositor::ScalableCompositor(const RenderSettings& s, MPI_Comm comm, int cuda_device,
                                       DepthCompositing algorithm)
    : m_s(s) {
  MPI_CHECK(MPI_Comm_dup(comm, &m_comm));
  MPI_CHECK(MPI_Comm_set_errhandler(m_comm, MPI_ERRORS_RETURN));
  MPI_CHECK(MPI_Comm_rank(m_comm, &m_rank));
  MPI_CHECK(MPI_Comm_size(m_comm, &m_size));
  m_algorithm = resolveCompositing(algorithm, m_size);
#ifndef SPH_RENDER_CUDA
  cuda_device = -1;
#endif
  std::string error, desc;
  try {
    if (m_algorithm == DepthCompositing::BinarySwap && (m_size & (m_size - 1)) != 0)
      throw std::invalid_argument(
          fmt::format("binary swap needs a power-of-two rank count, not {}", m_size));
    if (cuda_device >= 0) {
      try {
        m_r = std::make_unique<FrameRenderer>(m_s, cuda_device, true);
      } catch (const std::exception& e) {
        desc = fmt::format("no EGL context on CUDA device {} ({}); ", cuda_device, e.what());
      }
    }
    if (!m_r) m_r = std::make_unique<FrameRenderer>(m_s, -1, true);
    desc += m_r->description();
#ifdef SPH_RENDER_CUDA
    if (cuda_device >= 0) {
      m_gpu = std::make_unique<GpuField>(cuda_device);
      m_gpu_path = true;
    }
#endif
  } catch (const std::exception& e) {
    error = fmt::format("scalable compositing: rank {} cannot set up its renderer: {}", m_rank,
                        e.what());
  }
  agreeOnError(m_comm, error);
  m_desc = fmt::format("{}; every rank raycasts its own surface, {} depth compositing", desc,
                       compositingName(m_algorithm));
}

ScalableCompositor::~ScalableCompositor() {
  m_gpu.reset();
  m_r.reset();
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized && m_comm != MPI_COMM_NULL) MPI_Comm_free(&m_comm);
}

Image ScalableCompositor::render(Backend& b) {
  m_t = FrameTimes{};
  auto t0 = Clock::now();
  // 1 extract (owned fluid only; ghosts are never flagged).
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  std::size_t count = 0;
  std::vector<uint32_t> surface;
  Backend::DeviceSurface ds;
  if (m_gpu_path) {
    if (!b.deviceSurface(ds))
      throw std::logic_error("compositing: the GPU field path needs a CUDA backend");
    count = ds.count;
  } else {
    surface = b.surfaceParticles();
    b.download(m_host);
    count = surface.size();
  }
  m_t.extract_ms = msSince(t0);
  m_t.surface_particles = count;

  // 2 box, as exact mode (compositor.cpp): lo by MIN, hi by MIN of -hi.
  t0 = Clock::now();
  if (!m_s.field.domain_bounds && count > 0) {
#ifdef SPH_RENDER_CUDA
    if (m_gpu_path) m_gpu->surfaceBounds(ds.pos, ds.indices, ds.count, m_s.field.r, lo, hi);
#endif
    if (!m_gpu_path)
      surfaceBounds(m_host.x.data(), m_host.y.data(), m_host.z.data(), surface.data(), count,
                    m_s.field.r, lo, hi);
  }
  float box[6];
  for (int a = 0; a < 3; ++a) {
    box[a] = count > 0 ? lo[a] : INFINITY;
    box[3 + a] = count > 0 ? -hi[a] : INFINITY;
  }
  unsigned long long n_local = count, n_total = 0;
  MPI_CHECK(MPI_Barrier(m_comm));
  const auto tc0 = Clock::now();
  MPI_CHECK(MPI_Allreduce(MPI_IN_PLACE, box, 6, MPI_FLOAT, MPI_MIN, m_comm));
  MPI_CHECK(MPI_Allreduce(&n_local, &n_total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, m_comm));
  double composite = msSince(tc0);
  for (int a = 0; a < 3; ++a) {
    lo[a] = n_total > 0 ? box[a] : 0.0f;
    hi[a] = n_total > 0 ? -box[3 + a] : 0.0f;
  }
  const FieldGrid g = frameGrid(m_s, lo, hi);
  float cell[3];
  int od[3];
  occupancyGrid(m_s, g, cell, od);

  // 3 field of this rank's particles over the global grid, then its sub-box.
  std::vector<float> field, points;
  std::vector<uint8_t> occ;
#ifdef SPH_RENDER_CUDA
  if (m_gpu_path) {
    m_gpu->computeField(g, ds.pos, ds.indices, ds.count);
    m_gpu->computeOccupancy(ds.pos, ds.vel, ds.n, g.origin, cell, od);
    m_gpu->gatherPoints(ds.pos, ds.indices, ds.count);
    field = m_gpu->downloadField();
    occ = m_gpu->downloadOccupancy();
    points = m_gpu->downloadPoints(ds.count);
  }
#endif
  if (!m_gpu_path) {
    field = computeDistanceField(g, m_host.x.data(), m_host.y.data(), m_host.z.data(),
                                 surface.data(), count);
    occ = hostOccupancy(m_host, g, cell, od);
    points = surfacePoints(m_host, surface);
  }
  int begin[3];
  const FieldGrid sub = fieldSubBox(g, field, begin);
  const std::vector<float> sub_field = cropField(g, field, sub, begin);
  const double field_ms = msSince(t0) - composite;

  // 4 occupancy of every rank's fluid.
  if (occ.size() > std::size_t(INT_MAX))
    throw std::runtime_error(fmt::format(
        "compositing: {} occupancy cells exceed one MPI message (2^31 - 1)", occ.size()));
  MPI_CHECK(MPI_Barrier(m_comm));  // the time below is the reduction's, not the wait
  auto tc = Clock::now();
  MPI_CHECK(MPI_Allreduce(MPI_IN_PLACE, occ.data(), int(occ.size()), MPI_UNSIGNED_CHAR, MPI_MAX,
                          m_comm));
  composite += msSince(tc);

  // 5 raycast of this rank's sub-field.
  std::vector<float> depth;
  const Image img = m_r->raycastDepth(g, sub, od, sub_field.data(), occ.data(), points.data(),
                                      count, depth);
  m_t.field_ms = field_ms + m_r->times().field_ms;
  m_t.raycast_ms = m_r->times().raycast_ms;
  std::copy(sub.dims, sub.dims + 3, m_t.field_dims);

  // 6 depth compositing onto rank 0 (after a barrier: the time is the exchange's own).
  const std::size_t n = std::size_t(img.width) * std::size_t(img.height);
  std::vector<DepthPixel> px(n);
  for (std::size_t i = 0; i < n; ++i) {
    px[i].depth = depth[i];
    std::memcpy(&px[i].rgba, img.rgba.data() + 4 * i, 4);
  }
  MPI_CHECK(MPI_Barrier(m_comm));
  tc = Clock::now();
  const std::vector<DepthPixel> out = compositeDepth(px, m_comm, m_algorithm);
  composite += msSince(tc);
  m_t.composite_ms = composite;
  m_t.surface_particles = std::size_t(n_total);
  if (m_rank != 0) return Image{};
  Image frame;
  frame.width = img.width;
  frame.height = img.height;
  frame.rgba.resize(4 * n);
  for (std::size_t i = 0; i < n; ++i) std::memcpy(frame.rgba.data() + 4 * i, &out[i].rgba, 4);
  return frame;
}

}  // namespace sph
