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
  // 1-3 as exact mode (fillRankField), the box's all-reduce timed after a barrier; then the
  // sub-box of the field this rank's surface touches.
  RankField rf = fillRankField(b, m_s, m_comm, m_gpu_path, m_gpu.get(), m_host, true, m_t);
  const auto t0 = Clock::now();
  const FieldGrid& g = rf.grid;
  const int* od = rf.occ_dims;
  const std::vector<float>& field = rf.field;
  std::vector<uint8_t>& occ = rf.occ;
  const std::vector<float>& points = rf.points;
  const std::size_t count = rf.count;
  const unsigned long long n_total = rf.total;
  double composite = rf.reduce_ms;
  int begin[3];
  const FieldGrid sub = fieldSubBox(g, field, begin);
  const std::vector<float> sub_field = cropField(g, field, sub, begin);
  const double field_ms = m_t.field_ms + msSince(t0);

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
