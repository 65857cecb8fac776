// PNG files of rendered frames: 8-bit RGB, compressed with zlib's deflate. The reader takes what
// the writer makes (8-bit RGB or RGBA, not interlaced, any of the five row filters), which is
// what the tests need to check a screenshot; every length in the file is bounded.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/status.h"

namespace emotion::render {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3, rows top to bottom

  struct Rgb {
    std::uint8_t r, g, b;
  };
  // The pixel at (x, y), y counted from the top. Requires 0 <= x < width, 0 <= y < height.
  Rgb At(int x, int y) const;
};

// Largest picture the reader accepts, so that a hostile header cannot ask for gigabytes.
inline constexpr int kMaxImageSide = 8192;

std::string EncodePng(const Image& image);
Status WritePng(const std::string& path, const Image& image);

Result<Image> DecodePng(std::string_view bytes);
Result<Image> ReadPng(const std::string& path);

}  // namespace emotion::render
