// Single-channel 8- or 16-bit images, read and written through OpenImageIO.
// Pixels are stored row-major without padding; a 16-bit image keeps its full
// range (no rescaling to 8 bits).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace retrotrack {

struct Image {
  int width = 0;
  int height = 0;
  int bits = 8;  // 8 or 16
  // Exactly one of these holds width * height pixels, per `bits`.
  std::vector<uint8_t> data8;
  std::vector<uint16_t> data16;

  void Allocate(int w, int h, int bits_per_pixel);  // reuses capacity
  int MaxValue() const { return bits == 8 ? 255 : 65535; }
  bool empty() const { return width == 0 || height == 0; }
};

struct ImageWriteOptions {
  // zlib level for PNG (0-9); 1 is several times faster than the default
  // and only slightly larger on noisy dark images.
  int png_compression = 1;
};

// Reads a single-channel 8- or 16-bit image (PNG, TIFF, anything OpenImageIO
// reads). Throws IoError naming the file and the reason (missing, corrupt,
// truncated, more than one channel, unsupported depth). Reuses `image`'s
// buffers.
void ReadImage(const std::string& path, Image* image);

// Writes PNG or TIFF by the file's extension; IoError on failure.
void WriteImage(const std::string& path, const Image& image,
                const ImageWriteOptions& options = {});

}  // namespace retrotrack
