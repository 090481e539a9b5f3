// sph_image_diff A.png B.png [DIFF.png]: how far two frames of the same size differ, for the
// scalable-compositing tests (tests/mpi/render_scalable.sh). One line:
//   mean M max X differing D of N pixels (F over 8) rows R0-R1 cols C0-C1
// M: mean absolute difference over all R, G, B values (0-255 units), X: the largest, D: pixels
// with any difference, F: pixels off by more than 8 in a channel, R/C: the box that holds the
// differing pixels. DIFF.png: |A - B| per channel times 8 (black where equal).
// Exit 0, or 2 on a usage error, unreadable files or different sizes.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "render/png_io.h"

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4) {
    std::fprintf(stderr, "usage: sph_image_diff A.png B.png [DIFF.png]\n");
    return 2;
  }
  try {
    const sph::Image a = sph::readPng(argv[1]), b = sph::readPng(argv[2]);
    if (a.width != b.width || a.height != b.height) {
      std::fprintf(stderr, "sizes differ: %dx%d and %dx%d\n", a.width, a.height, b.width,
                   b.height);
      return 2;
    }
    sph::Image d = a;
    double sum = 0;
    int max = 0;
    long long differing = 0, large = 0;
    int r0 = a.height, r1 = -1, c0 = a.width, c1 = -1;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        const std::size_t p = 4 * (std::size_t(y) * std::size_t(a.width) + std::size_t(x));
        int worst = 0;
        for (int c = 0; c < 3; ++c) {
          const int e = std::abs(int(a.rgba[p + std::size_t(c)]) - int(b.rgba[p + std::size_t(c)]));
          sum += e;
          worst = std::max(worst, e);
          d.rgba[p + std::size_t(c)] = uint8_t(std::min(255, 8 * e));
        }
        d.rgba[p + 3] = 255;
        max = std::max(max, worst);
        if (worst > 0) {
          ++differing;
          r0 = std::min(r0, y), r1 = std::max(r1, y), c0 = std::min(c0, x), c1 = std::max(c1, x);
        }
        if (worst > 8) ++large;
      }
    const long long n = (long long)a.width * a.height;
    std::printf("mean %.4f max %d differing %lld of %lld pixels (%lld over 8) rows %d-%d cols %d-%d\n",
                sum / double(3 * n), max, differing, n, large, r0, r1, c0, c1);
    if (argc == 4) sph::writePng(argv[3], d);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
