#include "modules/core/output_file.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <mutex>

#include "modules/core/errors.h"

namespace retrotrack {

namespace {

std::mutex& KeptMutex() {
  static std::mutex mutex;
  return mutex;
}

std::vector<std::string>& Kept() {
  static std::vector<std::string> kept;
  return kept;
}

}  // namespace

std::string PartialPath(const std::string& path) {
  const size_t slash = path.rfind('/');
  const size_t name = slash == std::string::npos ? 0 : slash + 1;
  const size_t dot = path.rfind('.');
  // A dot that starts the name (".hidden") is not an extension.
  if (dot == std::string::npos || dot <= name) return path + ".partial";
  return path.substr(0, dot) + ".partial" + path.substr(dot);
}

OutputFile::OutputFile(const std::string& path) : path_(path) {
  struct stat st;
  direct_ = ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode);
  if (direct_ && S_ISDIR(st.st_mode)) {
    throw IoError(path + ": cannot write: it is a folder");
  }
  partial_path_ = direct_ ? path : PartialPath(path);
  file_ = std::fopen(partial_path_.c_str(), "wb");
  if (file_ == nullptr) {
    throw IoError(path + ": cannot create" +
                  (direct_ ? std::string() : " " + partial_path_) + ": " +
                  std::strerror(errno));
  }
}

OutputFile::~OutputFile() {
  if (file_ == nullptr) return;
  // Not committed: whole rows so far, or unknown bytes after a failure.
  const bool write_ok = std::fflush(file_) == 0 && std::ferror(file_) == 0 && !failed_;
  const bool only_header = std::ftell(file_) <= header_bytes_;
  const bool close_ok = std::fclose(file_) == 0;
  file_ = nullptr;
  if (direct_) return;
  if (write_ok && close_ok && !only_header) {
    std::lock_guard<std::mutex> lock(KeptMutex());
    Kept().push_back(partial_path_);
  } else {
    std::remove(partial_path_.c_str());
  }
}

void OutputFile::Fail(const std::string& what, int error) {
  failed_ = true;
  throw IoError(path_ + ": " + what + ": " + std::strerror(error));
}

void OutputFile::Write(const char* data, size_t size) {
  if (file_ == nullptr) throw IoError(path_ + ": write after close");
  if (size > 0 && std::fwrite(data, 1, size, file_) != size)
    Fail("cannot write", errno);
}

void OutputFile::Flush() {
  if (file_ != nullptr && std::fflush(file_) != 0) Fail("cannot write", errno);
}

void OutputFile::EndHeader() {
  if (file_ != nullptr) header_bytes_ = std::ftell(file_);
}

void OutputFile::Commit() {
  if (file_ == nullptr) throw IoError(path_ + ": committed twice");
  const int flushed = std::fflush(file_);
  const int flush_error = errno;
  const bool stream_error = std::ferror(file_) != 0;
  const int closed = std::fclose(file_);
  const int close_error = errno;
  file_ = nullptr;
  if (flushed != 0 || stream_error || closed != 0 || failed_) {
    if (!direct_) std::remove(partial_path_.c_str());
    failed_ = true;
    const int error = flushed != 0 ? flush_error : closed != 0 ? close_error : EIO;
    throw IoError(path_ + ": cannot write: " + std::strerror(error));
  }
  if (!direct_ && std::rename(partial_path_.c_str(), path_.c_str()) != 0) {
    const int error = errno;
    std::remove(partial_path_.c_str());
    failed_ = true;
    throw IoError(path_ + ": cannot rename " + partial_path_ +
                  " to it: " + std::strerror(error));
  }
  committed_ = true;
}

void WriteFileAtomically(const std::string& path, const std::string& text) {
  OutputFile file(path);
  file.Write(text);
  file.Commit();
}

std::vector<std::string> KeptPartialFiles() {
  std::lock_guard<std::mutex> lock(KeptMutex());
  return Kept();
}

}  // namespace retrotrack
