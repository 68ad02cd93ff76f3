// Image files, with libpng and libtiff directly: their errors come back as
// our one-line message (through the libraries' error callbacks, never
// printed by them), a truncated file is an error rather than an image with
// its tail missing, and the size is checked from the header before a row is
// allocated. Any other format goes through OpenImageIO, in a module loaded
// only then (oiio_plugin.h): it brings about 270 shared libraries, 120 MB and
// 0.4 s of start-up that every command would otherwise pay.
#include "modules/image/image.h"

#include <dlfcn.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include <tiffio.h>

#include "modules/core/errors.h"
#include "modules/core/file_kind.h"
#include "modules/core/output_file.h"
#include "modules/image/oiio_plugin.h"

namespace retrotrack {

namespace {

// The header's size against the limits: IoError naming both sizes.
void CheckSize(const std::string& path, int64_t width, int64_t height,
               const ImageReadLimits& limits) {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (limits.expected_width > 0 &&
      (width != limits.expected_width || height != limits.expected_height)) {
    throw IoError(path + ": image is " + size + ", expected " +
                  std::to_string(limits.expected_width) + "x" +
                  std::to_string(limits.expected_height) + " (its camera's size)");
  }
  if (width * height > limits.max_pixels) {
    throw IoError(path + ": the header claims " + size + " pixels, more than the " +
                  std::to_string(limits.max_pixels) + " allowed: refused unread");
  }
}

// A PNG being read. libpng reports errors by longjmp from its error
// callback back to the setjmp in Header() or Rows(); nothing between the two
// owns memory, so nothing leaks, and the message is kept in `error` for the
// IoError.
class PngFile {
 public:
  explicit PngFile(std::FILE* file) : file_(file) {
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, this, &PngFile::OnError,
                                  &PngFile::OnWarning);
    if (png_ != nullptr) info_ = png_create_info_struct(png_);
    if (png_ != nullptr) png_set_read_fn(png_, this, &PngFile::OnRead);
  }
  ~PngFile() { png_destroy_read_struct(&png_, &info_, nullptr); }
  PngFile(const PngFile&) = delete;
  PngFile& operator=(const PngFile&) = delete;

  // Reads the chunks up to the pixels: false with `error` set on failure.
  bool Header() {
    if (png_ == nullptr || info_ == nullptr) return Fail("out of memory");
    if (setjmp(png_jmpbuf(png_))) return false;
    png_read_info(png_, info_);
    width = png_get_image_width(png_, info_);
    height = png_get_image_height(png_, info_);
    bit_depth = png_get_bit_depth(png_, info_);
    color_type = png_get_color_type(png_, info_);
    return true;
  }

  // Decodes every row into rows[y] (one byte or one native-endian 16-bit
  // word a pixel) and reads on to the end of the file's chunks.
  bool Rows(png_bytep* rows) {
    if (setjmp(png_jmpbuf(png_))) return false;
    if (bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png_);
    if (bit_depth == 16) png_set_swap(png_);  // PNG is big-endian
    png_set_interlace_handling(png_);
    png_read_update_info(png_, info_);
    png_read_image(png_, rows);
    png_read_end(png_, nullptr);
    return true;
  }

  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  char error[200] = "";

 private:
  bool Fail(const char* why) {
    std::snprintf(error, sizeof(error), "%s", why);
    return false;
  }
  static void OnError(png_structp png, png_const_charp message) {
    auto* self = static_cast<PngFile*>(png_get_error_ptr(png));
    std::snprintf(self->error, sizeof(self->error), "%s", message);
    png_longjmp(png, 1);
  }
  // Warnings (a known-incorrect sRGB profile, an unknown chunk) leave the
  // pixels as they are: not the user's concern here.
  static void OnWarning(png_structp, png_const_charp) {}
  static void OnRead(png_structp png, png_bytep data, size_t length) {
    auto* self = static_cast<PngFile*>(png_get_io_ptr(png));
    if (std::fread(data, 1, length, self->file_) != length) {
      png_error(png, std::ferror(self->file_)
                         ? "read error"
                         : "truncated (the file ends inside the image)");
    }
  }

  std::FILE* file_;
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

void ReadPng(const std::string& path, std::FILE* file, Image* image,
             const ImageReadLimits& limits) {
  PngFile png(file);
  if (!png.Header()) throw IoError(path + ": not a valid PNG: " + png.error);
  if (png.color_type != PNG_COLOR_TYPE_GRAY) {
    const int channels = (png.color_type & PNG_COLOR_MASK_COLOR) ? 3 : 1;
    const int alpha = (png.color_type & PNG_COLOR_MASK_ALPHA) ? 1 : 0;
    throw IoError(path + ": expected a single-channel image, got " +
                  (png.color_type == PNG_COLOR_TYPE_PALETTE
                       ? std::string("a palette image")
                       : std::to_string(channels + alpha) + " channels"));
  }
  CheckSize(path, png.width, png.height, limits);
  const int bits = png.bit_depth == 16 ? 16 : 8;
  image->Allocate(static_cast<int>(png.width), static_cast<int>(png.height), bits);
  std::vector<png_bytep> rows(png.height);
  for (png_uint_32 y = 0; y < png.height; ++y) {
    rows[y] = bits == 8
                  ? image->data8.data() + static_cast<size_t>(y) * png.width
                  : reinterpret_cast<png_bytep>(image->data16.data() +
                                                static_cast<size_t>(y) * png.width);
  }
  if (!png.Rows(rows.data())) throw IoError(path + ": not a valid PNG: " + png.error);
}

// libtiff reports through process-wide handlers: set once, they keep the
// first message of the thread's current call (the cause; later ones follow
// from it) instead of printing it.
thread_local std::string t_tiff_error;

void OnTiffError(const char*, const char* format, va_list args) {
  if (!t_tiff_error.empty()) return;
  char text[300];
  std::vsnprintf(text, sizeof(text), format, args);
  t_tiff_error = text;
}

void OnTiffWarning(const char*, const char*, va_list) {}  // unknown tags and such

void StartTiffCall() {
  static const bool installed = [] {
    TIFFSetErrorHandler(&OnTiffError);
    TIFFSetWarningHandler(&OnTiffWarning);
    return true;
  }();
  (void)installed;
  t_tiff_error.clear();
}

std::string TiffError(const char* otherwise) {
  return t_tiff_error.empty() ? otherwise : t_tiff_error;
}

struct TiffCloser {
  void operator()(TIFF* tiff) const { TIFFClose(tiff); }
};

// Tiles beyond this many pixels are refused before their buffer is
// allocated (the image's own size is checked by CheckSize).
constexpr int64_t kMaxTiffTilePixels = int64_t{1} << 24;

void ReadTiff(const std::string& path, Image* image, const ImageReadLimits& limits) {
  StartTiffCall();
  std::unique_ptr<TIFF, TiffCloser> tiff(TIFFOpen(path.c_str(), "r"));
  if (!tiff) throw IoError(path + ": not a valid TIFF: " + TiffError("cannot open"));
  TIFF* t = tiff.get();
  uint32_t width = 0, height = 0;
  uint16_t channels = 1, bits = 1, format = SAMPLEFORMAT_UINT,
           photometric = PHOTOMETRIC_MINISBLACK;
  if (!TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &width) ||
      !TIFFGetField(t, TIFFTAG_IMAGELENGTH, &height) || width == 0 || height == 0) {
    throw IoError(path + ": bad image dimensions");
  }
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &channels);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &format);
  TIFFGetField(t, TIFFTAG_PHOTOMETRIC, &photometric);
  if (photometric == PHOTOMETRIC_PALETTE) {
    throw IoError(path + ": expected a single-channel image, got a palette image");
  }
  if (channels != 1) {
    throw IoError(path + ": expected a single-channel image, got " +
                  std::to_string(channels) + " channels");
  }
  if ((bits != 8 && bits != 16) || format != SAMPLEFORMAT_UINT) {
    throw IoError(path + ": expected 8- or 16-bit integer pixels, got " +
                  std::to_string(bits) + "-bit " +
                  (format == SAMPLEFORMAT_IEEEFP ? "floating-point" : "integer") +
                  " samples");
  }
  CheckSize(path, width, height, limits);
  image->Allocate(static_cast<int>(width), static_cast<int>(height), bits);
  const size_t pixel_bytes = bits / 8;
  uint8_t* pixels = bits == 8 ? image->data8.data()
                              : reinterpret_cast<uint8_t*>(image->data16.data());
  const auto fail = [&](const char* otherwise) {
    throw IoError(path + ": " + TiffError(otherwise));
  };
  if (TIFFIsTiled(t)) {
    uint32_t tile_w = 0, tile_h = 0;
    TIFFGetField(t, TIFFTAG_TILEWIDTH, &tile_w);
    TIFFGetField(t, TIFFTAG_TILELENGTH, &tile_h);
    if (tile_w == 0 || tile_h == 0 ||
        static_cast<int64_t>(tile_w) * tile_h > kMaxTiffTilePixels) {
      throw IoError(path + ": tiles of " + std::to_string(tile_w) + "x" +
                    std::to_string(tile_h) + " pixels: refused");
    }
    std::vector<uint8_t> tile(static_cast<size_t>(tile_w) * tile_h * pixel_bytes);
    for (uint32_t y0 = 0; y0 < height; y0 += tile_h) {
      for (uint32_t x0 = 0; x0 < width; x0 += tile_w) {
        if (TIFFReadTile(t, tile.data(), x0, y0, 0, 0) < 0) {
          fail("read failed (corrupt or truncated)");
        }
        const uint32_t w = std::min(tile_w, width - x0);
        for (uint32_t y = y0; y < std::min(height, y0 + tile_h); ++y) {
          std::memcpy(pixels + (static_cast<size_t>(y) * width + x0) * pixel_bytes,
                      tile.data() + static_cast<size_t>(y - y0) * tile_w * pixel_bytes,
                      w * pixel_bytes);
        }
      }
    }
  } else {
    if (static_cast<size_t>(TIFFScanlineSize64(t)) != width * pixel_bytes) {
      throw IoError(path + ": unsupported TIFF layout");
    }
    for (uint32_t y = 0; y < height; ++y) {
      if (TIFFReadScanline(t, pixels + static_cast<size_t>(y) * width * pixel_bytes, y,
                           0) < 0) {
        fail("read failed (corrupt or truncated)");
      }
    }
  }
  if (photometric == PHOTOMETRIC_MINISWHITE) {
    // 0 is white: turned round so that bright is large, as in every image
    // retrotrack reads.
    if (bits == 8) {
      for (uint8_t& v : image->data8) v = static_cast<uint8_t>(255 - v);
    } else {
      for (uint16_t& v : image->data16) v = static_cast<uint16_t>(65535 - v);
    }
  }
}

void WriteTiff(const std::string& partial, const std::string& path,
               const Image& image) {
  StartTiffCall();
  std::unique_ptr<TIFF, TiffCloser> tiff(TIFFOpen(partial.c_str(), "w"));
  if (!tiff) throw IoError(path + ": cannot create: " + TiffError("cannot open"));
  TIFF* t = tiff.get();
  TIFFSetField(t, TIFFTAG_IMAGEWIDTH, static_cast<uint32_t>(image.width));
  TIFFSetField(t, TIFFTAG_IMAGELENGTH, static_cast<uint32_t>(image.height));
  TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, uint16_t{1});
  TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, static_cast<uint16_t>(image.bits));
  TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, uint16_t{SAMPLEFORMAT_UINT});
  TIFFSetField(t, TIFFTAG_PHOTOMETRIC, uint16_t{PHOTOMETRIC_MINISBLACK});
  TIFFSetField(t, TIFFTAG_PLANARCONFIG, uint16_t{PLANARCONFIG_CONTIG});
  TIFFSetField(t, TIFFTAG_COMPRESSION, uint16_t{COMPRESSION_NONE});
  TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(t, 0));
  const size_t row_bytes = static_cast<size_t>(image.width) * (image.bits / 8);
  const uint8_t* pixels = image.bits == 8
                              ? image.data8.data()
                              : reinterpret_cast<const uint8_t*>(image.data16.data());
  for (int y = 0; y < image.height; ++y) {
    // libtiff's scanline API takes a non-const buffer; it does not write it.
    if (TIFFWriteScanline(t, const_cast<uint8_t*>(pixels + y * row_bytes),
                          static_cast<uint32_t>(y), 0) < 0) {
      throw IoError(path + ": cannot write: " + TiffError("write failed"));
    }
  }
  if (!TIFFFlush(t))
    throw IoError(path + ": cannot write: " + TiffError("write failed"));
}

// A PNG being written; errors come back as for PngFile.
void WritePng(const std::string& partial, const std::string& path, const Image& image,
              int compression) {
  struct Writer {
    std::FILE* file = nullptr;
    png_structp png = nullptr;
    png_infop info = nullptr;
    char error[200] = "";
    ~Writer() {
      png_destroy_write_struct(&png, &info);
      if (file != nullptr) std::fclose(file);
    }
    static void OnError(png_structp png, png_const_charp message) {
      auto* self = static_cast<Writer*>(png_get_error_ptr(png));
      std::snprintf(self->error, sizeof(self->error), "%s", message);
      png_longjmp(png, 1);
    }
    static void OnWarning(png_structp, png_const_charp) {}
  } w;
  w.file = std::fopen(partial.c_str(), "wb");
  if (w.file == nullptr)
    throw IoError(path + ": cannot create: " + std::strerror(errno));
  w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &w, &Writer::OnError,
                                  &Writer::OnWarning);
  if (w.png != nullptr) w.info = png_create_info_struct(w.png);
  if (w.png == nullptr || w.info == nullptr) throw IoError(path + ": out of memory");
  if (setjmp(png_jmpbuf(w.png))) throw IoError(path + ": cannot write: " + w.error);
  // Nothing set before the setjmp is changed after it (-Wclobbered).
  const size_t row_bytes = static_cast<size_t>(image.width) * (image.bits / 8);
  const uint8_t* pixels = image.bits == 8
                              ? image.data8.data()
                              : reinterpret_cast<const uint8_t*>(image.data16.data());
  png_init_io(w.png, w.file);
  png_set_compression_level(w.png, compression);
  png_set_IHDR(w.png, w.info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), image.bits, PNG_COLOR_TYPE_GRAY,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(w.png, w.info);
  if (image.bits == 16) png_set_swap(w.png);  // PNG is big-endian
  for (int y = 0; y < image.height; ++y) {
    png_write_row(w.png, const_cast<png_bytep>(pixels + y * row_bytes));
  }
  png_write_end(w.png, nullptr);
  std::FILE* file = w.file;
  w.file = nullptr;
  if (std::fflush(file) != 0 || std::ferror(file)) {
    const int error = errno;
    std::fclose(file);
    throw IoError(path + ": cannot write: " + std::strerror(error));
  }
  if (std::fclose(file) != 0) {
    throw IoError(path + ": cannot write: " + std::strerror(errno));
  }
}

// Where the OpenImageIO module is looked for: beside an installed
// retrotrack (PREFIX/lib/retrotrack, found from the executable's own path),
// the install prefix it was configured with, and the build tree.
std::vector<std::string> PluginDirs() {
  std::vector<std::string> dirs;
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n > 0) {
    exe[n] = '\0';
    std::string bin(exe);
    bin = bin.substr(0, bin.rfind('/'));
    dirs.push_back(bin.substr(0, bin.rfind('/')) + "/lib/retrotrack");
  }
  dirs.push_back(RETROTRACK_PLUGIN_INSTALL_DIR);
  dirs.push_back(RETROTRACK_PLUGIN_BUILD_DIR);
  return dirs;
}

// The module's reader, loaded on first use; nullptr with `why` when it
// cannot be.
RetrotrackOiioRead OiioReader(std::string* why) {
  static std::string error;
  static const RetrotrackOiioRead read = []() -> RetrotrackOiioRead {
    for (const std::string& dir : PluginDirs()) {
      const std::string file = dir + "/" + kOiioPluginFile;
      void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (handle == nullptr) {
        if (error.empty() || access(file.c_str(), F_OK) == 0) error = dlerror();
        continue;
      }
      void* symbol = dlsym(handle, kOiioReadSymbol);
      if (symbol != nullptr) return reinterpret_cast<RetrotrackOiioRead>(symbol);
      error = file + ": no " + kOiioReadSymbol;
    }
    return nullptr;
  }();
  if (read == nullptr) *why = error;
  return read;
}

struct AllocRequest {
  const std::string* path;
  const ImageReadLimits* limits;
  Image* image;
  std::string refused;  // CheckSize's message
};

void* AllocForPlugin(void* user, int width, int height, int bits, char* error,
                     size_t error_size) {
  auto* request = static_cast<AllocRequest*>(user);
  try {
    CheckSize(*request->path, width, height, *request->limits);
  } catch (const IoError& e) {
    request->refused = e.what();
    std::snprintf(error, error_size, "refused");
    return nullptr;
  }
  request->image->Allocate(width, height, bits);
  return bits == 8 ? static_cast<void*>(request->image->data8.data())
                   : static_cast<void*>(request->image->data16.data());
}

// Any other format OpenImageIO reads (spec section 4), through its module.
void ReadWithOpenImageIO(const std::string& path, Image* image,
                         const ImageReadLimits& limits) {
  std::string why;
  const RetrotrackOiioRead read = OiioReader(&why);
  if (read == nullptr) {
    throw IoError(path + ": neither PNG nor TIFF, and OpenImageIO's reader (" +
                  std::string(kOiioPluginFile) + ") cannot be loaded: " + why);
  }
  AllocRequest request{&path, &limits, image, ""};
  char error[512] = "";
  if (read(path.c_str(), &AllocForPlugin, &request, error, sizeof(error)) != 0) {
    if (!request.refused.empty()) throw IoError(request.refused);
    throw IoError(path + ": " + error);
  }
}

}  // namespace

void Image::Allocate(int w, int h, int bits_per_pixel) {
  width = w;
  height = h;
  bits = bits_per_pixel;
  const size_t n = static_cast<size_t>(w) * h;
  if (bits == 8) {
    data8.resize(n);
    data16.clear();
  } else {
    data16.resize(n);
    data8.clear();
  }
}

void ReadImage(const std::string& path, Image* image, const ImageReadLimits& limits) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw IoError(path + ": cannot open: " + std::strerror(errno));
  png_byte signature[8] = {};
  const size_t n = std::fread(signature, 1, sizeof(signature), file.get());
  // A folder opens but cannot be read (EISDIR); say so, not "Not a PNG file".
  if (std::ferror(file.get()))
    throw IoError(path + ": cannot read: " + std::strerror(errno));
  if (n == 0) throw IoError(path + ": empty file, not an image");
  if (n == sizeof(signature) && png_sig_cmp(signature, 0, sizeof(signature)) == 0) {
    std::rewind(file.get());
    ReadPng(path, file.get(), image, limits);
    return;
  }
  file.reset();
  // A log or a JSON file given for an image: say what it is, not what the
  // image library makes of it.
  const std::string kind =
      FileKindOfText(std::string_view(reinterpret_cast<const char*>(signature), n));
  const std::string text_kind = kind.empty() ? FileKindOfFile(path) : kind;
  if (!text_kind.empty() && text_kind.find("image") == std::string::npos) {
    throw IoError(path + ": not an image: this is " + text_kind);
  }
  if (kind == "a TIFF image") {
    ReadTiff(path, image, limits);
    return;
  }
  ReadWithOpenImageIO(path, image, limits);
}

void WriteImage(const std::string& path, const Image& image,
                const ImageWriteOptions& options) {
  // Written beside its name with the same extension and renamed into place:
  // an interrupted simulation leaves no image that looks whole
  // (modules/core/output_file.h).
  const size_t dot = path.rfind('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != "png" && ext != "tif" && ext != "tiff") {
    throw IoError(path + ": cannot write '." + ext + "' images: png, tif or tiff");
  }
  const std::string partial = PartialPath(path);
  try {
    if (ext == "png") {
      WritePng(partial, path, image, options.png_compression);
    } else {
      WriteTiff(partial, path, image);
    }
  } catch (...) {
    std::remove(partial.c_str());
    throw;
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    const int error = errno;
    std::remove(partial.c_str());
    throw IoError(path + ": cannot rename " + partial +
                  " to it: " + std::strerror(error));
  }
}

}  // namespace retrotrack
