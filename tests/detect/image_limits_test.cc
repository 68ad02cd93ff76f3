// What an image's header may claim before any pixel is decoded
// (modules/image ImageReadLimits): a 1 kB PNG claiming 100,000 x 100,000
// pixels (a decompression bomb) is refused from its header, at once; an
// image of the wrong size for its camera is refused naming both sizes.
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "modules/core/errors.h"
#include "modules/image/image.h"

namespace retrotrack {
namespace {

std::string Dir() {
  const std::string dir = std::string(RETROTRACK_BINARY_DIR) + "/image_limits_test";
  std::filesystem::create_directories(dir);
  return dir;
}

uint32_t Crc32(const std::string& bytes) {
  uint32_t crc = 0xffffffffu;
  for (unsigned char c : bytes) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xffffffffu;
}

std::string BigEndian(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16),
          static_cast<char>(v >> 8), static_cast<char>(v)};
}

std::string Chunk(const std::string& type, const std::string& data) {
  return BigEndian(static_cast<uint32_t>(data.size())) + type + data +
         BigEndian(Crc32(type + data));
}

// A PNG whose (valid) header claims width x height 8-bit pixels of
// color_type (0: grey, 2: RGB), with 900 bytes of data: what a bomb looks
// like to a reader before decoding.
std::string WriteClaimingPng(int width, int height, char color_type = 0) {
  const std::string ihdr = BigEndian(width) + BigEndian(height) +
                           std::string("\x08", 1) + std::string(1, color_type) +
                           std::string("\x00\x00\x00", 3);
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + Chunk("IHDR", ihdr) +
                          Chunk("IDAT", std::string(900, '\x78')) + Chunk("IEND", "");
  const std::string path = Dir() + "/claims_" + std::to_string(width) + ".png";
  std::ofstream(path, std::ios::binary) << png;
  return path;
}

TEST(ImageLimits, ADecompressionBombIsRefusedFromItsHeader) {
  const std::string path = WriteClaimingPng(100000, 100000);
  ASSERT_LT(std::filesystem::file_size(path), 1100u);
  Image image;
  const auto start = std::chrono::steady_clock::now();
  try {
    ReadImage(path, &image);
    FAIL() << "the bomb was read";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("100000x100000"), std::string::npos) << what;
    EXPECT_NE(what.find("refused unread"), std::string::npos) << what;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 0.1);
  EXPECT_EQ(image.data8.capacity(), 0u);  // nothing allocated
}

TEST(ImageLimits, TheCamerasSizeIsCheckedBeforeDecoding) {
  // Within the pixel limit, but not the camera's size: refused unread too.
  const std::string path = WriteClaimingPng(3000, 2000);
  ImageReadLimits limits;
  limits.expected_width = 2448;
  limits.expected_height = 2048;
  Image image;
  try {
    ReadImage(path, &image, limits);
    FAIL() << "the wrong size was read";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("3000x2000, expected 2448x2048"), std::string::npos) << what;
  }
  EXPECT_EQ(image.data8.capacity(), 0u);
}

TEST(ImageLimits, AnImageOfTheExpectedSizeIsRead) {
  Image written;
  written.Allocate(12, 8, 8);
  for (size_t i = 0; i < written.data8.size(); ++i) written.data8[i] = i % 251;
  const std::string path = Dir() + "/small.png";
  WriteImage(path, written);
  ImageReadLimits limits;
  limits.expected_width = 12;
  limits.expected_height = 8;
  limits.max_pixels = 96;
  Image image;
  ReadImage(path, &image, limits);
  EXPECT_EQ(image.data8, written.data8);
  limits.max_pixels = 95;
  EXPECT_THROW(ReadImage(path, &image, limits), IoError);
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in),
                     std::istreambuf_iterator<char>());
}

Image Ramp(int width, int height, int bits) {
  Image image;
  image.Allocate(width, height, bits);
  for (int i = 0; i < width * height; ++i) {
    if (bits == 8) image.data8[i] = static_cast<uint8_t>((i * 7) % 256);
    if (bits == 16) image.data16[i] = static_cast<uint16_t>((i * 2731) % 65536);
  }
  return image;
}

TEST(ImageRead, PngAndTiffReadBackAsWritten) {
  // PNG through libpng (byte order swapped for 16 bits), TIFF through
  // libtiff: both give back exactly what was written.
  for (const char* ext : {"png", "tif"}) {
    for (int bits : {8, 16}) {
      const Image written = Ramp(37, 23, bits);
      const std::string path = Dir() + "/ramp" + std::to_string(bits) + "." + ext;
      WriteImage(path, written);
      Image image;
      ReadImage(path, &image);
      EXPECT_EQ(image.width, 37);
      EXPECT_EQ(image.height, 23);
      EXPECT_EQ(image.bits, bits) << path;
      EXPECT_EQ(image.data8, written.data8) << path;
      EXPECT_EQ(image.data16, written.data16) << path;
    }
  }
}

TEST(ImageRead, ATruncatedPngIsOneErrorOfOurs) {
  // Cut inside the pixels, and cut only the last chunk (IEND): both refused
  // with one message naming the file, and libpng prints nothing itself.
  const Image written = Ramp(64, 48, 16);
  const std::string path = Dir() + "/whole.png";
  WriteImage(path, written);
  const std::string bytes = ReadBytes(path);
  ASSERT_GT(bytes.size(), 100u);
  for (size_t keep : {bytes.size() / 2, bytes.size() - 12}) {
    const std::string cut = Dir() + "/cut" + std::to_string(keep) + ".png";
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
    Image image;
    testing::internal::CaptureStderr();
    try {
      ReadImage(cut, &image);
      ADD_FAILURE() << cut << " was read";
    } catch (const IoError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(cut + ": not a valid PNG: truncated"), std::string::npos)
          << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
    EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  }
}

TEST(ImageRead, AColourPngIsRefusedFromItsHeader) {
  const std::string path = WriteClaimingPng(16, 16, 2);
  Image image;
  try {
    ReadImage(path, &image);
    FAIL() << "the colour image was read";
  } catch (const IoError& e) {
    EXPECT_NE(
        std::string(e.what()).find("expected a single-channel image, got 3 channels"),
        std::string::npos)
        << e.what();
  }
}

// A 1 kB TIFF whose header claims 100,000 x 100,000 pixels: refused from
// the header as the PNG one is, nothing allocated.
TEST(ImageLimits, ATiffBombIsRefusedFromItsHeader) {
  const Image small = Ramp(16, 16, 8);
  const std::string path = Dir() + "/bomb.tif";
  WriteImage(path, small);
  std::string bytes = ReadBytes(path);
  // Little-endian TIFF: the first IFD's entries 256 (width) and 257
  // (height), SHORT or LONG, set to 100000 as LONG.
  const uint32_t ifd = static_cast<uint8_t>(bytes[4]) |
                       static_cast<uint8_t>(bytes[5]) << 8 |
                       static_cast<uint8_t>(bytes[6]) << 16 |
                       static_cast<uint32_t>(static_cast<uint8_t>(bytes[7])) << 24;
  const int entries =
      static_cast<uint8_t>(bytes[ifd]) | static_cast<uint8_t>(bytes[ifd + 1]) << 8;
  int patched = 0;
  for (int k = 0; k < entries; ++k) {
    char* e = &bytes[ifd + 2 + 12 * k];
    const int tag = static_cast<uint8_t>(e[0]) | static_cast<uint8_t>(e[1]) << 8;
    if (tag != 256 && tag != 257) continue;
    e[2] = 4;  // LONG
    e[3] = 0;
    const uint32_t value = 100000;
    for (int b = 0; b < 4; ++b) e[8 + b] = static_cast<char>((value >> (8 * b)) & 0xff);
    ++patched;
  }
  ASSERT_EQ(patched, 2);
  std::ofstream(path, std::ios::binary) << bytes;
  Image image;
  try {
    ReadImage(path, &image);
    FAIL() << "the bomb was read";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("100000x100000"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(image.data8.capacity(), 0u);
}

bool OpenImageIOLoaded() {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    if (line.find("libOpenImageIO") != std::string::npos) return true;
  }
  return false;
}

// PNG and TIFF are read without OpenImageIO (its 270 libraries are not even
// loaded); any other format it reads (spec section 4), here an 8- and a
// 16-bit PGM, goes through its module, loaded then.
TEST(ImageRead, OtherFormatsGoThroughOpenImageIOLoadedOnlyForThem) {
  for (const char* ext : {"png", "tif"}) {
    const std::string path = Dir() + "/plain." + ext;
    WriteImage(path, Ramp(8, 4, 16));
    Image image;
    ReadImage(path, &image);
  }
  EXPECT_FALSE(OpenImageIOLoaded());
  for (int bits : {8, 16}) {
    const Image ramp = Ramp(9, 5, bits);
    std::string pgm = "P5\n9 5\n" + std::to_string(bits == 8 ? 255 : 65535) + "\n";
    for (int i = 0; i < 9 * 5; ++i) {
      if (bits == 8) {
        pgm += static_cast<char>(ramp.data8[i]);
      } else {  // big-endian
        pgm += static_cast<char>(ramp.data16[i] >> 8);
        pgm += static_cast<char>(ramp.data16[i] & 0xff);
      }
    }
    const std::string path = Dir() + "/ramp" + std::to_string(bits) + ".pgm";
    std::ofstream(path, std::ios::binary) << pgm;
    Image image;
    ReadImage(path, &image);
    EXPECT_EQ(image.width, 9);
    EXPECT_EQ(image.height, 5);
    EXPECT_EQ(image.bits, bits);
    EXPECT_EQ(image.data8, ramp.data8);
    // OpenImageIO's PNM reader rounds 16-bit values above 32767 by up to one
    // DN (it goes through a float scale); its reading, not ours.
    ASSERT_EQ(image.data16.size(), ramp.data16.size());
    for (size_t i = 0; i < ramp.data16.size(); ++i) {
      EXPECT_LE(std::abs(image.data16[i] - ramp.data16[i]), 1) << i;
    }
    // The camera's size is checked before the module decodes a pixel.
    ImageReadLimits limits;
    limits.expected_width = 10;
    limits.expected_height = 5;
    Image refused;
    try {
      ReadImage(path, &refused, limits);
      FAIL() << "a wrongly sized PGM was read";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("image is 9x5, expected 10x5"),
                std::string::npos)
          << e.what();
    }
    EXPECT_EQ(refused.data8.capacity() + refused.data16.capacity(), 0u);
  }
  EXPECT_TRUE(OpenImageIOLoaded());
}

}  // namespace
}  // namespace retrotrack
