#include "image/png.h"

#include <zlib.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "emotion/file_read.h"

namespace emotion::render {
namespace {

// A file of the largest image, stored without compression, is under 256 MiB.
constexpr std::size_t kMaxPngFileBytes = std::size_t{256} << 20;
constexpr std::array<std::uint8_t, 8> kSignature = {137, 'P', 'N', 'G', 13, 10, 26, 10};

void PutU32(std::string& out, std::uint32_t v) {
  out.push_back(static_cast<char>(v >> 24));
  out.push_back(static_cast<char>(v >> 16));
  out.push_back(static_cast<char>(v >> 8));
  out.push_back(static_cast<char>(v));
}

std::uint32_t GetU32(std::string_view b, std::size_t at) {
  auto byte = [&](std::size_t i) {
    return static_cast<std::uint32_t>(static_cast<std::uint8_t>(b[at + i]));
  };
  return byte(0) << 24 | byte(1) << 16 | byte(2) << 8 | byte(3);
}

void PutChunk(std::string& out, const char type[4], std::string_view data) {
  PutU32(out, static_cast<std::uint32_t>(data.size()));
  std::string body(type, 4);
  body.append(data);
  out.append(body);
  PutU32(out, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(body.data()),
                                               static_cast<uInt>(body.size()))));
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

Image::Rgb Image::At(int x, int y) const {
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                         static_cast<std::size_t>(x)) *
                        3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

std::string EncodePng(const Image& image) {
  const auto row_bytes = static_cast<std::size_t>(image.width) * 3;
  // Filter "up" (2) on every row: rendered pictures are smooth vertically, and it is simple.
  std::string raw;
  raw.reserve((row_bytes + 1) * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(2);
    const std::uint8_t* row = image.rgb.data() + static_cast<std::size_t>(y) * row_bytes;
    const std::uint8_t* above = y > 0 ? row - row_bytes : nullptr;
    for (std::size_t i = 0; i < row_bytes; ++i) {
      raw.push_back(static_cast<char>(row[i] - (above ? above[i] : 0)));
    }
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_size,
            reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()), 6);
  packed.resize(packed_size);

  std::string out(kSignature.begin(), kSignature.end());
  std::string header;
  PutU32(header, static_cast<std::uint32_t>(image.width));
  PutU32(header, static_cast<std::uint32_t>(image.height));
  header += std::string("\x08\x02\x00\x00\x00", 5);  // 8 bits, RGB, deflate, filters, no interlace
  PutChunk(out, "IHDR", header);
  PutChunk(out, "IDAT", packed);
  PutChunk(out, "IEND", "");
  return out;
}

Status WritePng(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() !=
          static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3) {
    return Status::InvalidArgument("png: image size and pixel count do not match");
  }
  const std::string bytes = EncodePng(image);
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!file) return Status::Io("cannot write " + path);
  return Status::Ok();
}

Result<Image> DecodePng(std::string_view b) {
  if (b.size() < kSignature.size() ||
      b.substr(0, 8) != std::string_view(reinterpret_cast<const char*>(kSignature.data()), 8)) {
    return Status::Corrupt("png: not a PNG file (signature)");
  }
  Image image;
  int channels = 0;
  std::string packed;
  std::size_t at = 8;
  bool ended = false;
  while (!ended) {
    if (b.size() - at < 12)
      return Status::Corrupt("png: chunk header cut off at byte " + std::to_string(at));
    const std::uint32_t length = GetU32(b, at);
    if (length > b.size() - at - 12)
      return Status::Corrupt("png: chunk at byte " + std::to_string(at) + " runs past the end");
    const std::string_view type = b.substr(at + 4, 4);
    const std::string_view data = b.substr(at + 8, length);
    const std::uint32_t crc = GetU32(b, at + 8 + length);
    if (crc != static_cast<std::uint32_t>(
                   crc32(0, reinterpret_cast<const Bytef*>(b.data() + at + 4), length + 4))) {
      return Status::Corrupt("png: bad checksum of chunk " + std::string(type));
    }
    if (type == "IHDR") {
      if (length != 13)
        return Status::Corrupt("png: IHDR is " + std::to_string(length) + " bytes, not 13");
      const std::uint32_t w = GetU32(data, 0), h = GetU32(data, 4);
      if (w == 0 || h == 0 || w > kMaxImageSide || h > kMaxImageSide) {
        return Status::Unsupported("png: size " + std::to_string(w) + "x" + std::to_string(h) +
                                   " out of range");
      }
      const auto depth = static_cast<std::uint8_t>(data[8]),
                 colour = static_cast<std::uint8_t>(data[9]);
      if (depth != 8 || (colour != 2 && colour != 6) || data[12] != 0) {
        return Status::Unsupported("png: only 8-bit RGB or RGBA without interlace is read");
      }
      image.width = static_cast<int>(w);
      image.height = static_cast<int>(h);
      channels = colour == 2 ? 3 : 4;
    } else if (type == "IDAT") {
      packed.append(data);
    } else if (type == "IEND") {
      ended = true;
    }
    at += 12 + length;
  }
  if (channels == 0) return Status::Corrupt("png: no IHDR chunk");
  const std::size_t stride =
      static_cast<std::size_t>(image.width) * static_cast<std::size_t>(channels);
  uLongf raw_size = static_cast<uLongf>((stride + 1) * static_cast<std::size_t>(image.height));
  std::string raw(raw_size, '\0');
  const uLongf expected = raw_size;
  if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &raw_size,
                 reinterpret_cast<const Bytef*>(packed.data()),
                 static_cast<uLong>(packed.size())) != Z_OK ||
      raw_size != expected) {
    return Status::Corrupt("png: image data does not inflate to " + std::to_string(expected) +
                           " bytes");
  }
  std::vector<std::uint8_t> pixels(stride * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    const auto filter = static_cast<std::uint8_t>(raw[static_cast<std::size_t>(y) * (stride + 1)]);
    const auto* in = reinterpret_cast<const std::uint8_t*>(raw.data()) +
                     static_cast<std::size_t>(y) * (stride + 1) + 1;
    std::uint8_t* out = pixels.data() + static_cast<std::size_t>(y) * stride;
    const std::uint8_t* up = y > 0 ? out - stride : nullptr;
    for (std::size_t i = 0; i < stride; ++i) {
      const int a =
          i >= static_cast<std::size_t>(channels) ? out[i - static_cast<std::size_t>(channels)] : 0;
      const int u = up ? up[i] : 0;
      const int c = (up && i >= static_cast<std::size_t>(channels))
                        ? up[i - static_cast<std::size_t>(channels)]
                        : 0;
      int predicted = 0;
      switch (filter) {
        case 0:
          predicted = 0;
          break;
        case 1:
          predicted = a;
          break;
        case 2:
          predicted = u;
          break;
        case 3:
          predicted = (a + u) / 2;
          break;
        case 4:
          predicted = Paeth(a, u, c);
          break;
        default:
          return Status::Corrupt("png: row " + std::to_string(y) + " has unknown filter " +
                                 std::to_string(filter));
      }
      out[i] = static_cast<std::uint8_t>(in[i] + predicted);
    }
  }
  image.rgb.resize(static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) *
                   3);
  for (std::size_t p = 0;
       p < static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height); ++p) {
    for (int c = 0; c < 3; ++c)
      image.rgb[p * 3 + static_cast<std::size_t>(c)] =
          pixels[p * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)];
  }
  return image;
}

Result<Image> ReadPng(const std::string& path) {
  Result<std::string> bytes = ReadFileAtMost(path, kMaxPngFileBytes);
  if (!bytes.ok()) return bytes.status();
  Result<Image> image = DecodePng(*bytes);
  if (!image.ok()) return image.status().WithContext(path);
  return image;
}

}  // namespace emotion::render
