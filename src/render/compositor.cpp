#include "render/compositor.h"

#include <fmt/format.h>

#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "core/mpi_check.h"
#include "render/distance_field.h"
#include "render/gpu_field.h"
#include "render/scalable_compositor.h"

namespace sph {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void agree(MPI_Comm comm, int rank, int size, const std::string& error) {
  int mine = error.empty() ? size : rank, first = size;
  MPI_CHECK(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm));
  if (first == size) return;
  char msg[1024] = {0};
  if (rank == first) std::snprintf(msg, sizeof msg, "%s", error.c_str());
  MPI_CHECK(MPI_Bcast(msg, sizeof msg, MPI_CHAR, first, comm));
  throw std::runtime_error(msg);
}

}  // namespace

void agreeOnError(MPI_Comm comm, const std::string& error) {
  agree(comm, mpiRank(comm), mpiSize(comm), error);
}

std::unique_ptr<Compositor> makeCompositor(const std::string& mode, const std::string& depth,
                                           const RenderSettings& s, MPI_Comm comm,
                                           int cuda_device) {
  if (mode == "scalable") {
    DepthCompositing a = DepthCompositing::Automatic;
    if (depth == "binary_swap") a = DepthCompositing::BinarySwap;
    else if (depth == "direct_send") a = DepthCompositing::DirectSend;
    else if (depth != "auto")
      throw std::invalid_argument("render.depth_compositing: unknown value '" + depth + "'");
    return std::make_unique<ScalableCompositor>(s, comm, cuda_device, a);
  }
  if (mode != "exact")
    throw std::invalid_argument("render.compositing: unknown mode '" + mode + "'");
  return std::make_unique<ExactCompositor>(s, comm, cuda_device);
}

ExactCompositor::ExactCompositor(const RenderSettings& s, MPI_Comm comm, int cuda_device)
    : m_s(s) {
  MPI_CHECK(MPI_Comm_dup(comm, &m_comm));
  MPI_CHECK(MPI_Comm_set_errhandler(m_comm, MPI_ERRORS_RETURN));
  MPI_CHECK(MPI_Comm_rank(m_comm, &m_rank));
  MPI_CHECK(MPI_Comm_size(m_comm, &m_size));
#ifndef SPH_RENDER_CUDA
  cuda_device = -1;
#endif
  // Rank 0 chooses the path as one rank does (frames.cpp): the CUDA device's EGL context if it
  // can be made, else the CPU field path.
  std::string error;
  int gpu = 0;
  if (m_rank == 0) {
    try {
      if (cuda_device >= 0) {
        try {
          m_root = std::make_unique<FrameRenderer>(m_s, cuda_device);
        } catch (const std::exception& e) {
          m_desc = fmt::format("no EGL context on CUDA device {} ({}); ", cuda_device, e.what());
        }
      }
      if (!m_root) m_root = std::make_unique<FrameRenderer>(m_s, -1);
      gpu = m_root->gpuPath() ? 1 : 0;
      m_desc += m_root->description();
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  agree(m_comm, m_rank, m_size, error);
  MPI_CHECK(MPI_Bcast(&gpu, 1, MPI_INT, 0, m_comm));
  m_gpu_path = gpu != 0;
#ifdef SPH_RENDER_CUDA
  if (m_gpu_path) {
    try {
      if (cuda_device < 0) throw std::runtime_error("rank without a CUDA device");
      m_gpu = std::make_unique<GpuField>(cuda_device);
    } catch (const std::exception& e) {
      error = fmt::format("compositing: rank {} cannot fill its field on CUDA device {}: {}",
                          m_rank, cuda_device, e.what());
    }
  }
#endif
  agree(m_comm, m_rank, m_size, error);
}

ExactCompositor::~ExactCompositor() {
  m_gpu.reset();
  m_root.reset();
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized && m_comm != MPI_COMM_NULL) MPI_Comm_free(&m_comm);
}

RankField fillRankField(Backend& b, const RenderSettings& s, MPI_Comm comm, bool gpu_path,
                        GpuField* gpu, ParticleStore& host, bool barrier, FrameTimes& t) {
  RankField r;
  auto t0 = Clock::now();
  // 1 extract.
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  std::vector<uint32_t> surface;
  Backend::DeviceSurface ds;
  if (gpu_path) {
    if (!b.deviceSurface(ds))
      throw std::logic_error("compositing: the GPU field path needs a CUDA backend");
    r.count = ds.count;
  } else {
    surface = b.surfaceParticles();
    b.download(host);
    r.count = surface.size();
  }
  t.extract_ms = msSince(t0);
  t.surface_particles = r.count;

  // 2 box: a rank without surface adds +inf.
  t0 = Clock::now();
  if (!s.field.domain_bounds && r.count > 0) {
#ifdef SPH_RENDER_CUDA
    if (gpu_path) gpu->surfaceBounds(ds.pos, ds.indices, ds.count, s.field.r, lo, hi);
#endif
    if (!gpu_path)
      surfaceBounds(host.x.data(), host.y.data(), host.z.data(), surface.data(), r.count,
                    s.field.r, lo, hi);
  }
  float box[6];
  for (int a = 0; a < 3; ++a) {
    box[a] = r.count > 0 ? lo[a] : INFINITY;
    box[3 + a] = r.count > 0 ? -hi[a] : INFINITY;
  }
  unsigned long long n_local = r.count;
  if (barrier) MPI_CHECK(MPI_Barrier(comm));
  const auto tc0 = Clock::now();
  MPI_CHECK(MPI_Allreduce(MPI_IN_PLACE, box, 6, MPI_FLOAT, MPI_MIN, comm));
  MPI_CHECK(MPI_Allreduce(&n_local, &r.total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm));
  r.reduce_ms = msSince(tc0);
  for (int a = 0; a < 3; ++a) {  // one rank's surfaceBounds() gives 0, 0 for no surface
    lo[a] = r.total > 0 ? box[a] : 0.0f;
    hi[a] = r.total > 0 ? -box[3 + a] : 0.0f;
  }
  r.grid = frameGrid(s, lo, hi);
  const FieldGrid& g = r.grid;
  occupancyGrid(s, g, r.cell, r.occ_dims);

  // 3 field, occupancy and points of this rank's particles over the global grid.
#ifdef SPH_RENDER_CUDA
  if (gpu_path) {
    gpu->computeField(g, ds.pos, ds.indices, ds.count);
    gpu->computeOccupancy(ds.pos, ds.vel, ds.n, g.origin, r.cell, r.occ_dims);
    gpu->gatherPoints(ds.pos, ds.indices, ds.count);
    r.field = gpu->downloadField();
    r.occ = gpu->downloadOccupancy();
    r.points = gpu->downloadPoints(ds.count);
  }
#endif
  if (!gpu_path) {
    r.field = computeDistanceField(g, host.x.data(), host.y.data(), host.z.data(),
                                   surface.data(), r.count);
    r.occ = hostOccupancy(host, g, r.cell, r.occ_dims);
    r.points = surfacePoints(host, surface);
  }
  t.field_ms = msSince(t0) - r.reduce_ms;
  return r;
}

Image ExactCompositor::render(Backend& b) {
  m_t = FrameTimes{};
  // 1-3: this rank's surface, the global grid, its field over that grid.
  RankField rf = fillRankField(b, m_s, m_comm, m_gpu_path, m_gpu.get(), m_host, false, m_t);
  const FieldGrid& g = rf.grid;
  const int* od = rf.occ_dims;
  std::vector<float>& field = rf.field;
  std::vector<uint8_t>& occ = rf.occ;
  const std::vector<float>& points = rf.points;
  const std::size_t count = rf.count;
  const unsigned long long n_total = rf.total;
  double composite = rf.reduce_ms;
  std::copy(g.dims, g.dims + 3, m_t.field_dims);

  // 4 composite onto rank 0.
  if (field.size() > std::size_t(INT_MAX) || n_total > (unsigned long long)(INT_MAX))
    throw std::runtime_error(fmt::format(
        "compositing: {} voxels / {} surface particles exceed one MPI message (2^31 - 1)",
        field.size(), n_total));
  const auto tc1 = Clock::now();
  const bool root = m_rank == 0;
  MPI_CHECK(MPI_Reduce(root ? MPI_IN_PLACE : field.data(), field.data(), int(field.size()),
                       MPI_FLOAT, MPI_MIN, 0, m_comm));
  MPI_CHECK(MPI_Reduce(root ? MPI_IN_PLACE : occ.data(), occ.data(), int(occ.size()),
                       MPI_UNSIGNED_CHAR, MPI_MAX, 0, m_comm));
  MPI_Datatype xyz;
  MPI_CHECK(MPI_Type_contiguous(3, MPI_FLOAT, &xyz));
  MPI_CHECK(MPI_Type_commit(&xyz));
  const int mine = int(count);
  std::vector<int> counts(root ? std::size_t(m_size) : 0), offsets(counts.size(), 0);
  MPI_CHECK(MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, m_comm));
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<float> all_points(root ? 3 * std::size_t(n_total) : 0);
  MPI_CHECK(MPI_Gatherv(points.data(), mine, xyz, all_points.data(), counts.data(),
                        offsets.data(), xyz, 0, m_comm));
  MPI_CHECK(MPI_Type_free(&xyz));
  composite += msSince(tc1);
  m_t.composite_ms = composite;

  // 5 raycast on rank 0.
  if (!root) return Image{};
  Image img = m_root->raycastHost(g, od, field.data(), occ.data(), all_points.data(),
                                  std::size_t(n_total));
  m_t.field_ms += m_root->times().field_ms;  // the uploads
  m_t.raycast_ms = m_root->times().raycast_ms;
  m_t.surface_particles = std::size_t(n_total);
  return img;
}

}  // namespace sph
