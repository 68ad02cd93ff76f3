// The bounds retrotrack puts on what it reads (docs/FORMATS.md, "Limits"):
// a file beyond one is refused with a message naming the file and the key,
// column or line, before its content is processed, so that an absurd input
// (a network of 10^9-pixel cameras, an object of 10^7 targets, a line of
// tens of megabytes, JSON nested a million deep) costs neither the memory
// nor the time it asks for. Each bound is far above anything real.
#pragma once

#include <cstddef>
#include <cstdint>

namespace retrotrack {

// A JSON file, checked before it is read: 256 MiB (a truth file of an hour
// of four cameras at 3 Hz is about 100 MB).
constexpr std::int64_t kMaxJsonFileBytes = std::int64_t{256} << 20;
// Arrays and objects inside each other (the files retrotrack writes nest
// at most 9 deep: a TCP report).
constexpr int kMaxJsonDepth = 100;
// One line of a CSV file or a TUM trajectory, its line break excluded: 1 MiB
// (a detections or pose log row is about 150 bytes).
constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;
// A name (camera id, object, target, tile): one file name's worth, since
// camera ids and object names become folder and file names.
constexpr std::size_t kMaxNameBytes = 255;
// Cameras in a network or a dataset.
constexpr int kMaxCameras = 1024;
// A camera's image: each side at most 65536 pixels and at most 2^27 pixels
// in all (128 MP; ImageReadLimits, modules/image/image.h, applies the same
// bound to an image's header).
constexpr int kMaxImageSide = 65536;
constexpr std::int64_t kMaxImagePixels = std::int64_t{1} << 27;
// Targets, and tiles, of one object.
constexpr int kMaxTargetsPerObject = 100000;
constexpr int kMaxTilesPerObject = 100000;
// Frames of one dataset: a million (92 hours at 3 Hz).
constexpr int kMaxFrames = 1000000;
// A number read from a JSON, CSV or TUM file (a coordinate, a focal length,
// a time in seconds): at most 10^15 in magnitude. Past it a millimetre has no
// digits left, and squares and sums of such values overflow to infinity.
constexpr double kMaxNumberMagnitude = 1e15;
// Worker threads a command may be asked for (--threads).
constexpr int kMaxThreads = 1024;

}  // namespace retrotrack
