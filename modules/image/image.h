// Single-channel 8- or 16-bit images, read and written as PNG (libpng) and
// TIFF (libtiff).
// Pixels are stored row-major without padding; a 16-bit image keeps its full
// range (no rescaling to 8 bits).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "modules/core/limits.h"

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

// What an image's header may claim before any pixel is decoded: a file of a
// kilobyte can claim 100,000 x 100,000 pixels (a decompression bomb).
struct ImageReadLimits {
  // The size the image must have (its camera's); 0: any size within
  // max_pixels.
  int expected_width = 0;
  int expected_height = 0;
  // 2^27 pixels: 128 MP, 256 MB at 16 bits; far above any camera's sensor.
  // A network's camera may not be larger either (modules/core/limits.h).
  int64_t max_pixels = kMaxImagePixels;
};

// Reads a single-channel 8- or 16-bit PNG or TIFF image (TIFF: stripped or
// tiled, any compression libtiff decodes). Throws IoError naming the file and the
// reason (missing, corrupt, truncated, more than one channel, unsupported depth, a size
// the limits refuse: checked from the header, before anything is allocated). Reuses
// `image`'s buffers.
void ReadImage(const std::string& path, Image* image,
               const ImageReadLimits& limits = ImageReadLimits());

// Writes PNG or TIFF by the file's extension; IoError on failure.
void WriteImage(const std::string& path, const Image& image,
                const ImageWriteOptions& options = {});

}  // namespace retrotrack
