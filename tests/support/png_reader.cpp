#include "png_reader.h"

#include <zlib.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

namespace emotion::testing {
namespace {

std::uint32_t Be32(const std::uint8_t* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) |
         p[3];
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

Image ReadPng(const std::string& path, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> f((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
  static const std::uint8_t kSig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (f.size() < 8 || std::memcmp(f.data(), kSig, 8) != 0) {
    *error = path + ": not a PNG file";
    return {};
  }
  Image img;
  int colour = 0, channels = 0;
  std::vector<std::uint8_t> idat;
  for (std::size_t pos = 8; pos + 12 <= f.size();) {
    const std::uint32_t len = Be32(&f[pos]);
    if (pos + 12 + len > f.size()) break;
    const std::string type(reinterpret_cast<const char*>(&f[pos + 4]), 4);
    const std::uint8_t* data = &f[pos + 8];
    if (type == "IHDR") {
      img.width = static_cast<int>(Be32(data));
      img.height = static_cast<int>(Be32(data + 4));
      colour = data[9];
      if (data[8] != 8 || (colour != 2 && colour != 6) || data[12] != 0) {
        *error = path + ": only 8-bit RGB/RGBA non-interlaced PNG is supported";
        return {};
      }
      channels = colour == 6 ? 4 : 3;
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + len);
    }
    pos += 12 + len;
  }
  if (img.width <= 0 || img.height <= 0 || img.width > 16384 || img.height > 16384) {
    *error = path + ": bad PNG size";
    return {};
  }
  const std::size_t stride = static_cast<std::size_t>(img.width) * channels;
  std::vector<std::uint8_t> raw((stride + 1) * img.height);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, idat.data(), idat.size()) != Z_OK || raw_len != raw.size()) {
    *error = path + ": PNG data does not inflate";
    return {};
  }
  std::vector<std::uint8_t> prev(stride, 0), cur(stride);
  img.rgba.resize(static_cast<std::size_t>(img.width) * img.height * 4);
  for (int y = 0; y < img.height; ++y) {
    const std::uint8_t filter = raw[y * (stride + 1)];
    const std::uint8_t* line = &raw[y * (stride + 1) + 1];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<std::size_t>(channels) ? cur[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= static_cast<std::size_t>(channels) ? prev[i - channels] : 0;
      int v = line[i];
      switch (filter) {
        case 1:
          v += a;
          break;
        case 2:
          v += b;
          break;
        case 3:
          v += (a + b) / 2;
          break;
        case 4:
          v += Paeth(a, b, c);
          break;
        default:
          break;
      }
      cur[i] = static_cast<std::uint8_t>(v);
    }
    for (int x = 0; x < img.width; ++x) {
      std::uint8_t* px = &img.rgba[(static_cast<std::size_t>(y) * img.width + x) * 4];
      for (int k = 0; k < 3; ++k) px[k] = cur[x * channels + k];
      px[3] = channels == 4 ? cur[x * channels + 3] : 255;
    }
    std::swap(prev, cur);
  }
  return img;
}

}  // namespace emotion::testing
