// Output files that never lie (issue 15): each is written beside its final
// name, as NAME.partial.EXT, and renamed into place only when complete. An
// interrupted, failed or disk-full command therefore never leaves a file
// under the final name that looks finished; a final name that existed before
// is untouched until the new file replaces it whole.
//
// Not committed (an exception, SIGINT), the partial file stays when every
// byte given to it was written and it holds more than its header: whole rows
// up to where the command stopped, under a name that says so, and
// KeptPartialFiles() lists it for the command's message. When a write failed
// (a full disk) it is removed: what it holds is not known.
//
// A final path that exists and is not a regular file (/dev/null, /dev/full,
// a FIFO, /dev/stdout) is written directly: it cannot be renamed over.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace retrotrack {

class OutputFile {
 public:
  // Creates the partial file (its folder must exist): IoError naming `path`.
  explicit OutputFile(const std::string& path);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Appends bytes; IoError naming the final path on failure (ENOSPC, EFBIG).
  void Write(const char* data, size_t size);
  void Write(const std::string& text) { Write(text.data(), text.size()); }
  void Flush();
  // Marks what was written so far as the file's header: a partial file with
  // nothing after its header holds no result and is removed, not kept.
  void EndHeader();
  // The stream, for fprintf-style writers; check with Write/Commit.
  std::FILE* stream() { return file_; }

  // Flushes, closes and renames the partial file to the final name: IoError
  // when anything failed (the partial file is then removed).
  void Commit();

  const std::string& path() const { return path_; }
  const std::string& partial_path() const { return partial_path_; }
  bool committed() const { return file_ == nullptr && committed_; }

 private:
  void Fail(const std::string& what, int error);

  std::string path_;
  std::string partial_path_;  // == path_ when written directly
  std::FILE* file_ = nullptr;
  bool direct_ = false;
  bool committed_ = false;
  bool failed_ = false;
  long header_bytes_ = 0;
};

// "dir/poses.csv" -> "dir/poses.partial.csv"; no extension: "name.partial".
std::string PartialPath(const std::string& path);

// Writes `text` to `path` through an OutputFile and commits it.
void WriteFileAtomically(const std::string& path, const std::string& text);

// The partial files kept by OutputFiles not committed in this process, in
// the order they were kept (for the command's final message).
std::vector<std::string> KeptPartialFiles();

}  // namespace retrotrack
