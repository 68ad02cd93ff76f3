#include "bench/work_dir.h"

#include <stdlib.h>

#include <cerrno>
#include <cstring>

#include "modules/core/errors.h"

namespace retrotrack {

namespace fs = std::filesystem;

WorkDir::WorkDir(const std::string& requested, const std::string& prefix)
    : path_(requested) {
  if (path_.empty()) {
    std::string pattern = fs::temp_directory_path() / (prefix + "_XXXXXX");
    if (mkdtemp(pattern.data()) == nullptr) {
      throw IoError(pattern + ": cannot create: " + std::strerror(errno));
    }
    path_ = pattern;
    temporary_ = true;
  } else {
    std::error_code ec;
    fs::create_directories(path_, ec);
    if (ec) throw IoError(path_.string() + ": cannot create: " + ec.message());
  }
}

WorkDir::~WorkDir() {
  std::error_code ec;
  if (temporary_) fs::remove_all(path_, ec);
}

}  // namespace retrotrack
