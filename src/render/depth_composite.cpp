#include "render/depth_composite.h"

#include <fmt/format.h>

#include <climits>
#include <stdexcept>

#include "core/mpi_check.h"

namespace sph {

namespace {

bool powerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

// Pixel range [begin, end) that rank r owns in direct send (and the gather's layout).
std::size_t share(std::size_t n, int ranks, int r) {
  return std::size_t((unsigned long long)n * (unsigned long long)r / (unsigned long long)ranks);
}

int bytesOf(std::size_t pixels) {
  const std::size_t b = pixels * sizeof(DepthPixel);
  if (b > std::size_t(INT_MAX))
    throw std::runtime_error(fmt::format(
        "depth compositing: {} pixels exceed one MPI message (2^31 - 1 bytes)", pixels));
  return int(b);
}

// Rank 0 gathers the ranges [begin, end) the ranks hold (disjoint, covering the image).
std::vector<DepthPixel> gatherRanges(const DepthPixel* part, std::size_t begin, std::size_t end,
                                     std::size_t n, MPI_Comm comm, int rank, int size) {
  int range[2] = {bytesOf(begin), bytesOf(end - begin)};
  std::vector<int> all(rank == 0 ? 2 * std::size_t(size) : 0);
  MPI_CHECK(MPI_Gather(range, 2, MPI_INT, all.data(), 2, MPI_INT, 0, comm));
  std::vector<int> counts, displs;
  std::vector<DepthPixel> out;
  if (rank == 0) {
    out.resize(n);
    for (int r = 0; r < size; ++r) {
      displs.push_back(all[2 * std::size_t(r)]);
      counts.push_back(all[2 * std::size_t(r) + 1]);
    }
  }
  MPI_CHECK(MPI_Gatherv(part, range[1], MPI_BYTE, out.data(), counts.data(), displs.data(),
                        MPI_BYTE, 0, comm));
  return out;
}

std::vector<DepthPixel> binarySwap(const std::vector<DepthPixel>& mine, MPI_Comm comm, int rank,
                                   int size) {
  const std::size_t n = mine.size();
  std::vector<DepthPixel> img = mine, in;
  std::size_t begin = 0, end = n;
  for (int bit = 1; bit < size; bit <<= 1) {
    const int partner = rank ^ bit;
    const bool lower = (rank & bit) == 0;  // this side holds the lower ranks of the pair
    const std::size_t mid = begin + (end - begin) / 2;
    const std::size_t keep_b = lower ? begin : mid, keep_e = lower ? mid : end;
    const std::size_t send_b = lower ? mid : begin, send_e = lower ? end : mid;
    in.resize(keep_e - keep_b);
    MPI_CHECK(MPI_Sendrecv(img.data() + send_b, bytesOf(send_e - send_b), MPI_BYTE, partner, bit,
                           in.data(), bytesOf(in.size()), MPI_BYTE, partner, bit, comm,
                           MPI_STATUS_IGNORE));
    // Ties go to the lower side: the partner's pixel wins only when strictly nearer, or, when
    // the partner is the lower side, also when equally near.
    for (std::size_t i = 0; i < in.size(); ++i) {
      DepthPixel& a = img[keep_b + i];
      const DepthPixel& b = in[i];
      if (lower ? b.depth < a.depth : b.depth <= a.depth) a = b;
    }
    begin = keep_b;
    end = keep_e;
  }
  return gatherRanges(img.data() + begin, begin, end, n, comm, rank, size);
}

std::vector<DepthPixel> directSend(const std::vector<DepthPixel>& mine, MPI_Comm comm, int rank,
                                   int size) {
  const std::size_t n = mine.size();
  const std::size_t my_b = share(n, size, rank), my_e = share(n, size, rank + 1);
  const std::size_t p = std::size_t(size);
  std::vector<int> sc(p, 0), sd(p, 0), rc(p, 0), rd(p, 0);
  for (int r = 0; r < size; ++r) {
    const std::size_t b = share(n, size, r), e = share(n, size, r + 1);
    sd[std::size_t(r)] = bytesOf(b);
    sc[std::size_t(r)] = bytesOf(e - b);
    rd[std::size_t(r)] = bytesOf(std::size_t(r) * (my_e - my_b));
    rc[std::size_t(r)] = bytesOf(my_e - my_b);
  }
  std::vector<DepthPixel> parts(std::size_t(size) * (my_e - my_b));
  MPI_CHECK(MPI_Alltoallv(mine.data(), sc.data(), sd.data(), MPI_BYTE, parts.data(), rc.data(),
                          rd.data(), MPI_BYTE, comm));
  // In rank order, strictly nearer wins: equal depths keep the lower rank.
  const std::size_t m = my_e - my_b;
  std::vector<DepthPixel> out(parts.begin(), parts.begin() + std::ptrdiff_t(m));
  for (int r = 1; r < size; ++r) {
    const DepthPixel* part = parts.data() + std::size_t(r) * m;
    for (std::size_t i = 0; i < m; ++i)
      if (part[i].depth < out[i].depth) out[i] = part[i];
  }
  return gatherRanges(out.data(), my_b, my_e, n, comm, rank, size);
}

}  // namespace

DepthCompositing resolveCompositing(DepthCompositing a, int ranks) {
  if (a != DepthCompositing::Automatic) return a;
  return powerOfTwo(ranks) ? DepthCompositing::BinarySwap : DepthCompositing::DirectSend;
}

const char* compositingName(DepthCompositing a) {
  switch (a) {
    case DepthCompositing::BinarySwap: return "binary swap";
    case DepthCompositing::DirectSend: return "direct send";
    default: return "automatic";
  }
}

std::vector<DepthPixel> compositeDepth(const std::vector<DepthPixel>& mine, MPI_Comm comm,
                                       DepthCompositing algorithm) {
  const int rank = mpiRank(comm), size = mpiSize(comm);
  algorithm = resolveCompositing(algorithm, size);
  if (algorithm == DepthCompositing::BinarySwap && !powerOfTwo(size))
    throw std::invalid_argument(
        fmt::format("depth compositing: binary swap needs a power-of-two rank count, not {}", size));
  if (size == 1) return mine;
  return algorithm == DepthCompositing::BinarySwap ? binarySwap(mine, comm, rank, size)
                                                   : directSend(mine, comm, rank, size);
}

}  // namespace sph
