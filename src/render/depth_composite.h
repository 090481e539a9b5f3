// Depth compositing of one image per MPI rank into one image on rank 0 (the image half of
// scalable compositing, scalable_compositor.h), the way IceT does it:
//   binary swap  (power-of-two rank counts) log2 P rounds; in round k the ranks r and r ^ 2^k
//                split the pixel range they hold in halves, each sends the other half to the
//                other and composites the half it keeps; after the last round every rank holds
//                1/P of the image, which rank 0 gathers. Each rank sends about one image's
//                pixels in all (1/2 + 1/4 + ...), spread over the rounds.
//   direct send  (any rank count) every rank owns 1/P of the pixels; all send every owner its
//                part (one all-to-all), each owner composites the P parts, rank 0 gathers.
// A pixel takes the nearest depth; equal depths go to the lower rank, so the result does not
// depend on the algorithm, the rank count's split or the order messages arrive in (it is the
// lexicographic minimum of (depth, rank) per pixel: deterministic).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace sph {

struct DepthPixel {
  float depth;    // the key: smaller is nearer
  uint32_t rgba;  // the colour's 4 bytes, as in Image::rgba
};
static_assert(sizeof(DepthPixel) == 8, "DepthPixel is sent as 8 bytes");

enum class DepthCompositing { Automatic, BinarySwap, DirectSend };

// Automatic: binary swap for a power-of-two rank count, else direct send.
DepthCompositing resolveCompositing(DepthCompositing a, int ranks);
const char* compositingName(DepthCompositing a);  // "binary swap", "direct send"

// Collective over comm; every rank passes an image of the same size. Returns the composited
// image on rank 0 and an empty vector elsewhere. BinarySwap needs a power-of-two rank count
// (std::invalid_argument otherwise, on every rank).
std::vector<DepthPixel> compositeDepth(const std::vector<DepthPixel>& mine, MPI_Comm comm,
                                       DepthCompositing algorithm);

}  // namespace sph
