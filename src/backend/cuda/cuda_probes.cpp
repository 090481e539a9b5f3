// CudaBackend::sampleProbes (backend.h): a probe sample from the particles on the device. The
// query's points, boxes and gauges are uploaded when the query changes; per sample one kernel
// (kernels/probes.cu) fills a few integer words (maxima, fractions, sums, the term count) and
// the point-probe rows, and only those cross PCIe: 8 bytes a word and 40 a term, against 44
// bytes a particle for the state a snapshot copies.
#include <cstring>

#include "backend/cuda/cuda_backend.h"
#include "probes_launch.cuh"

namespace sph {

namespace {

template <class T>
bool sameBytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool sameQuery(const ProbeQuery& a, const ProbeQuery& b) {
  return std::memcmp(&a.params, &b.params, sizeof a.params) == 0 && sameBytes(a.groups, b.groups) &&
         sameBytes(a.points, b.points) && sameBytes(a.gauges, b.gauges);
}

}  // namespace

void CudaBackend::uploadProbeQuery(const ProbeQuery& q) {
  ProbeBuffers& b = m_probe;
  if (b.uploaded && sameQuery(b.query, q)) return;
  auto put = [&](auto*& d, std::size_t& cap, const auto& v) {
    if (v.empty()) return;
    growDevice(d, cap, v.size(), false, 0);
    const std::size_t bytes = v.size() * sizeof(v[0]);
    CUDA_CHECK(cudaMemcpyAsync(d, v.data(), bytes, cudaMemcpyHostToDevice, m_stream));
    m_xfer["probes"] += bytes;
  };
  put(b.groups, b.groups_cap, q.groups);
  put(b.points, b.points_cap, q.points);
  put(b.gauges, b.gauges_cap, q.gauges);
  growDevice(b.words, b.words_cap, probeWordSum(q.params) + kWordTail, false, 0);
  // About half a support sphere of particles per point (a sensor on a wall face); a point in the
  // bulk has twice that and makes the first sample run again with room for all.
  growDevice(b.rows, b.rows_cap, 32 * q.points.size() + 64, false, 0);
  syncStream();  // the host copies above come from q, which the caller may change
  b.query = q;
  b.uploaded = true;
}

ProbePartial CudaBackend::sampleProbes(const ProbeQuery& q) {
  ProbePartial out = emptyPartial(q);
  if (m_n == 0) return out;
  beginStage("probes");
  uploadProbeQuery(q);
  ProbeBuffers& b = m_probe;
  const uint32_t head = probeWordSum(q.params), n_words = head + kWordTail;
  unsigned long long* h_words = staging<unsigned long long>(8, n_words);
  std::size_t rows = 0;
  for (;;) {
    CUDA_CHECK(cudaMemsetAsync(b.words, 0, n_words * sizeof(unsigned long long), m_stream));
    launchProbeSample(particles(m_cur), uint32_t(m_n), q.params, b.groups, b.points, b.gauges,
                      b.words, b.rows, uint32_t(b.rows_cap), m_stream);
    debugSync();
    CUDA_CHECK(cudaMemcpyAsync(h_words, b.words, n_words * sizeof(unsigned long long),
                               cudaMemcpyDeviceToHost, m_stream));
    syncStream();
    m_xfer["probes"] += n_words * sizeof(unsigned long long);
    rows = std::size_t(h_words[head + kWordRows]);
    if (rows <= b.rows_cap) break;
    growDevice(b.rows, b.rows_cap, rows + rows / 4, false, 0);  // and again: the same sample
  }
  ProbeRow* h_rows = staging<ProbeRow>(9, rows);
  if (rows > 0) {
    CUDA_CHECK(
        cudaMemcpyAsync(h_rows, b.rows, rows * sizeof(ProbeRow), cudaMemcpyDeviceToHost, m_stream));
    syncStream();
    m_xfer["probes"] += rows * sizeof(ProbeRow);
  }
  endStage();
  const uint32_t n_max = probeMaxima(q.params);
  for (uint32_t m = 0; m < n_max; ++m) out.maxima[m] = fromOrderedBits(h_words[m]);
  for (uint32_t f = 0; f < q.params.n_fraction; ++f)
    out.fraction[f] = static_cast<long long>(h_words[n_max + f]);
  out.dev_sum_fixed = static_cast<long long>(h_words[head + kWordDevSum]);
  out.fluid_count = static_cast<long long>(h_words[head + kWordFluidCount]);
  out.fluid_all = static_cast<long long>(h_words[head + kWordFluidAll]);
  addProbeRows(out, h_rows, rows);
  return out;
}

}  // namespace sph
