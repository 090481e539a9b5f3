// RGBA8 images and PNG files (libpng).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sph {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // row 0 = top
};

// Written to PATH.tmp and renamed, so a reader never sees half a file. Throws on failure.
void writePng(const std::string& path, const Image& img);
// Any PNG, converted to RGBA8. Throws std::runtime_error naming the file.
Image readPng(const std::string& path);

}  // namespace sph
