// libFuzzer targets for every reader of docs/FORMATS.md (issue 15). One
// source, built once per format with RETROTRACK_FUZZ_READER naming it: the
// input is written to a file and read by ReadSpecFile (read_format.h), so the
// fuzzer sees exactly the path a user's file takes.
//
// A reader refusing the input with FormatError, IoError or InputError is the
// expected outcome for bad input. Anything else is a finding: a crash, a
// sanitizer report, another exception escaping (its message would not name
// the file and field), a hang, or more memory than libFuzzer's limit.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz/read_format.h"
#include "modules/core/errors.h"
#include "modules/image/image.h"

namespace retrotrack {
namespace {

// The file the input goes to: one per process, with the format's extension
// (the image loader picks its decoder by it).
const std::string& InputPath(const char* extension) {
  static const std::string path =
      "/tmp/retrotrack-fuzz-" + std::to_string(getpid()) + "." + extension;
  return path;
}

void WriteInput(const std::string& path, const uint8_t* data, size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    std::perror(path.c_str());
    std::abort();
  }
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

// An image, as the frame pipeline reads it: with no camera, and against a
// camera's size (refused from the header when it differs).
void ReadImageFile(const std::string& path) {
  Image image;
  ReadImage(path, &image);
  ImageReadLimits camera;
  camera.expected_width = 48;
  camera.expected_height = 32;
  ReadImage(path, &image, camera);
}

}  // namespace
}  // namespace retrotrack

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = retrotrack::InputPath(RETROTRACK_FUZZ_EXTENSION);
  retrotrack::WriteInput(path, data, size);
  try {
    if (std::string(RETROTRACK_FUZZ_READER) == "image") {
      retrotrack::ReadImageFile(path);
    } else {
      retrotrack::ReadSpecFile(RETROTRACK_FUZZ_READER, path);
    }
  } catch (const retrotrack::FormatError&) {
  } catch (const retrotrack::IoError&) {
  } catch (const retrotrack::InputError&) {
  }
  return 0;
}
