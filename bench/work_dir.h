// A bench's working folder: the one asked for (created, kept), or a
// temporary one under the system's temporary folder, removed with this
// object.
#pragma once

#include <filesystem>
#include <string>

namespace retrotrack {

class WorkDir {
 public:
  // prefix names the temporary folder (prefix_XXXXXX); IoError when it
  // cannot be made.
  WorkDir(const std::string& requested, const std::string& prefix);
  ~WorkDir();
  WorkDir(const WorkDir&) = delete;
  WorkDir& operator=(const WorkDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  bool temporary_ = false;
};

}  // namespace retrotrack
