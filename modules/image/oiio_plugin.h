// The interface between ReadImage (image.cc) and the OpenImageIO reader
// module (oiio_plugin.cc), which ReadImage loads with dlopen only for an
// image that is neither PNG nor TIFF: OpenImageIO brings about 270 shared
// libraries (120 MB and 0.4 s of start-up) that every command would
// otherwise load. C linkage, so that nothing but these two functions crosses.
#pragma once

#include <cstddef>

extern "C" {

// Called by the reader once it knows the image's size and depth (8 or 16):
// the buffer for width * height pixels, row-major, native byte order; or
// NULL, with a one-line reason in `error`, to refuse the image (its size is
// checked there, before any pixel is decoded).
typedef void* (*RetrotrackImageAlloc)(void* user, int width, int height, int bits,
                                      char* error, size_t error_size);

// Reads a single-channel 8- or 16-bit image: 0 on success, otherwise 1 with
// a one-line reason in `error`.
typedef int (*RetrotrackOiioRead)(const char* path, RetrotrackImageAlloc alloc,
                                  void* user, char* error, size_t error_size);
}

namespace retrotrack {

constexpr char kOiioPluginFile[] = "libretrotrack_oiio.so";
constexpr char kOiioReadSymbol[] = "retrotrack_oiio_read";

}  // namespace retrotrack
