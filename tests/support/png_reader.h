// Decodes 8-bit RGB/RGBA, non-interlaced PNG files (what Chromium, Mesa screenshots and our own
// writer produce) so tests can look at pixels. Test-only; uses zlib for inflate.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace emotion::testing {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // width * height * 4
  const std::uint8_t* At(int x, int y) const {
    return &rgba[(static_cast<std::size_t>(y) * width + x) * 4];
  }
};

// Empty image (width 0) and a message in `error` when the file cannot be read.
Image ReadPng(const std::string& path, std::string* error);

}  // namespace emotion::testing
