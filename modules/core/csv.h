// The one CSV reader and writer of retrotrack (detections and pose logs).
// Plain comma-separated values with a header line; fields never contain
// commas or quotes (names and tags are restricted to exclude them), so no
// quoting is needed.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "modules/core/output_file.h"

namespace retrotrack {

// Reads one line of a text file into `line`, without its "\n" or "\r\n".
// kTooLong when the line holds more than max_bytes: then max_bytes and a
// byte of it were read and no more, so a file of one endless line costs no
// memory. kNulByte when it holds a NUL byte (a binary file, or a damaged
// one): the rest of that line is left unread. The line reader of CsvReader
// and of the TUM reader.
enum class LineRead { kEnd, kLine, kTooLong, kNulByte };
LineRead ReadTextLine(std::FILE* file, std::string* line, size_t max_bytes);

// Reads a CSV file line by line; the header maps names to columns, so readers
// find columns by their header name, not their position.
class CsvReader {
 public:
  // IoError if it cannot open it (or it is a folder); FormatError without a
  // header line.
  // `kind`: what the reader expects, as FileKindOfCsvHeader names it
  // (modules/core/file_kind.h; kDetectionsLogKind, kPoseLogKind).
  explicit CsvReader(const std::string& path, std::string kind = "");
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  const std::vector<std::string>& header() const { return header_; }
  // Column index of a header name, or -1.
  int Column(const std::string& name) const;
  // Column index; FormatError naming the file when the column is missing,
  // and what the file is when its header says (a pose log given for a
  // detections log) and that is not the reader's `kind`.
  int RequireColumn(const std::string& name) const;

  // Next row into fields; false at the end of the file. A row with a
  // different number of fields than the header, or a line longer than
  // kMaxLineBytes (modules/core/limits.h; refused unread), is a FormatError
  // naming the line.
  bool Next(std::vector<std::string>* fields);
  int line() const { return line_; }  // 1-based line number of the last row
  // The file offset of the next line, and a return to one: Seek(offset,
  // line) where line() was `line` when Tell() gave offset.
  long long Tell() const;
  void Seek(long long offset, int line);
  const std::string& path() const { return path_; }

  // Field parsers that throw FormatError naming file, line and column.
  double ParseDouble(const std::string& field, const std::string& column) const;
  long long ParseInteger(const std::string& field, const std::string& column) const;

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<std::string> header_;
  std::string kind_;
  std::string buffer_;
  int line_ = 0;
};

// Writes a CSV file through an OutputFile (modules/core/output_file.h):
// Close() renames it into place; destroyed unclosed (an error, SIGINT), it
// stays as NAME.partial.csv with the rows written so far.
class CsvWriter {
 public:
  CsvWriter(const std::string& path, const std::vector<std::string>& header);
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  void WriteRow(const std::vector<std::string>& fields);
  void Flush();
  void Close();

 private:
  std::string path_;
  OutputFile file_;
  bool closed_ = false;
  size_t columns_ = 0;
  std::vector<std::string> header_;  // names columns in error messages
  std::string line_buffer_;          // reused by WriteRow
};

// "%.*f" without trailing garbage; empty string for NaN.
std::string FormatFixed(double value, int decimals);

}  // namespace retrotrack
