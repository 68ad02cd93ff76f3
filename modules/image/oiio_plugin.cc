// OpenImageIO's reader as a module (oiio_plugin.h): every format it reads
// that ReadImage does not decode itself (PNG with libpng, TIFF with
// libtiff).
#include "modules/image/oiio_plugin.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

namespace {

// OpenImageIO's messages as one line: its lines (the plugin's and the
// library's, often the same twice) joined by "; ", repeats left out.
std::string JoinLines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' '))
      line.pop_back();
    if (!line.empty() && std::find(lines.begin(), lines.end(), line) == lines.end()) {
      lines.push_back(line);
    }
    start = end + 1;
  }
  std::string joined;
  for (const std::string& line : lines) joined += (joined.empty() ? "" : "; ") + line;
  return joined;
}

int Fail(const std::string& why, char* error, size_t error_size) {
  std::snprintf(error, error_size, "%s", why.c_str());
  return 1;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) int retrotrack_oiio_read(
    const char* path, RetrotrackImageAlloc alloc, void* user, char* error,
    size_t error_size) {
  try {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
      const std::string why = JoinLines(OIIO::geterror());
      return Fail(why.empty() ? "cannot open" : why, error, error_size);
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.nchannels != 1) {
      return Fail("expected a single-channel image, got " +
                      std::to_string(spec.nchannels) + " channels",
                  error, error_size);
    }
    int bits;
    if (spec.format == OIIO::TypeDesc::UINT8) {
      bits = 8;
    } else if (spec.format == OIIO::TypeDesc::UINT16) {
      bits = 16;
    } else {
      return Fail("expected 8- or 16-bit integer pixels, got " +
                      std::string(spec.format.c_str()),
                  error, error_size);
    }
    if (spec.width <= 0 || spec.height <= 0 || spec.depth != 1) {
      return Fail("bad image dimensions", error, error_size);
    }
    void* pixels = alloc(user, spec.width, spec.height, bits, error, error_size);
    if (pixels == nullptr) return 1;
    const OIIO::TypeDesc type =
        bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16;
    const bool ok = in->read_image(0, 0, 0, 1, type, pixels);
    std::string why = ok ? std::string() : JoinLines(in->geterror());
    in->close();
    if (!ok)
      return Fail(why.empty() ? "read failed (corrupt or truncated)" : why, error,
                  error_size);
    return 0;
  } catch (const std::exception& e) {
    return Fail(e.what(), error, error_size);
  }
}
