#include "modules/core/csv.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "modules/core/errors.h"
#include "modules/core/file_kind.h"
#include "modules/core/limits.h"
#include "modules/core/output_file.h"
#include "modules/core/provenance.h"

namespace retrotrack {

namespace {

// Splits a line at commas; "a,,b" has three fields. Reuses the strings of
// `fields`, so reading a long log does not allocate per row.
void SplitFields(const std::string& line, std::vector<std::string>* fields) {
  size_t count = 0;
  size_t begin = 0;
  while (true) {
    const size_t comma = line.find(',', begin);
    const size_t end = comma == std::string::npos ? line.size() : comma;
    if (count < fields->size()) {
      (*fields)[count].assign(line, begin, end - begin);
    } else {
      fields->emplace_back(line, begin, end - begin);
    }
    ++count;
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  fields->resize(count);
}

// A field in quotes for a message, line breaks shown as \n and \r, and its
// first 64 bytes only.
std::string Quoted(const std::string& field) {
  constexpr size_t kShownBytes = 64;
  std::string quoted = "\"";
  for (const char c : field.substr(0, kShownBytes)) {
    if (c == '\n') {
      quoted += "\\n";
    } else if (c == '\r') {
      quoted += "\\r";
    } else {
      quoted += c;
    }
  }
  return quoted + (field.size() > kShownBytes ? "...\"" : "\"");
}

// The message of a line ReadTextLine refused.
std::string Refused(const std::string& path, int line, LineRead read) {
  const std::string where = path + ": line " + std::to_string(line) + ": ";
  if (read == LineRead::kNulByte) return where + "holds a NUL byte: not a text file";
  return where + "longer than " + std::to_string(kMaxLineBytes) +
         " bytes (1 MiB): refused unread";
}

}  // namespace

LineRead ReadTextLine(std::FILE* file, std::string* line, size_t max_bytes) {
  line->clear();
  bool any = false;
  int c;
  // Byte by byte (getc_unlocked is a macro on the stream's buffer): fgets
  // cannot say how much it read when the line holds a NUL byte.
  while ((c = getc_unlocked(file)) != EOF) {
    any = true;
    if (c == '\n') break;
    if (c == '\0') return LineRead::kNulByte;
    // One byte over: a "\r" before the "\n" is not the line's.
    if (line->size() > max_bytes) return LineRead::kTooLong;
    line->push_back(static_cast<char>(c));
  }
  while (!line->empty() && (line->back() == '\n' || line->back() == '\r')) {
    line->pop_back();
  }
  if (line->size() > max_bytes) return LineRead::kTooLong;
  return any ? LineRead::kLine : LineRead::kEnd;
}

CsvReader::CsvReader(const std::string& path, std::string kind)
    : path_(path), kind_(std::move(kind)) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw IoError(path + ": is a directory, expected a CSV file");
  }
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throw IoError(path + ": cannot open: " + std::strerror(errno));
  RecordInput(path);
  // The header is the first line; a UTF-8 byte order mark before it is
  // dropped (spreadsheet programs write one).
  const LineRead got_header = ReadTextLine(file_, &buffer_, kMaxLineBytes);
  line_ = 1;
  if (got_header == LineRead::kTooLong || got_header == LineRead::kNulByte) {
    std::fclose(file_);
    file_ = nullptr;
    const std::string kind = FileKindOfFile(path);
    throw FormatError(Refused(path, 1, got_header) +
                      (kind.empty() ? "" : ": this is " + kind));
  }
  if (got_header == LineRead::kLine && buffer_.compare(0, 3, "\xEF\xBB\xBF") == 0) {
    buffer_.erase(0, 3);
  }
  if (got_header == LineRead::kEnd || buffer_.empty()) {
    std::fclose(file_);
    file_ = nullptr;
    throw FormatError(path + ": line 1: expected a header line");
  }
  // A JSON file given for a CSV one (a TCP report for a pose log) would
  // otherwise be reported by whatever its first line's commas give.
  const size_t first = buffer_.find_first_not_of(" \t");
  if (first != std::string::npos && (buffer_[first] == '{' || buffer_[first] == '[')) {
    std::fclose(file_);
    file_ = nullptr;
    const std::string kind = FileKindOfFile(path);
    throw FormatError(path + ": line 1: starts with '" + buffer_[first] +
                      "': this is " + (kind.empty() ? "a JSON file" : kind) +
                      ", expected a CSV file with a header line");
  }
  SplitFields(buffer_, &header_);
  for (size_t i = 0; i < header_.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (header_[k] == header_[i]) {
        std::fclose(file_);
        file_ = nullptr;
        const std::string& name = header_[i];
        throw FormatError(path + ": line 1: column " +
                          (name.size() > 64 ? name.substr(0, 64) + "..." : name) +
                          ": duplicate column name");
      }
    }
  }
}

CsvReader::~CsvReader() {
  if (file_ != nullptr) std::fclose(file_);
}

int CsvReader::Column(const std::string& name) const {
  for (size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int CsvReader::RequireColumn(const std::string& name) const {
  const int column = Column(name);
  if (column < 0) {
    std::string header;
    for (const std::string& h : header_) header += (header.empty() ? "" : ",") + h;
    const std::string kind = FileKindOfCsvHeader(header);
    throw FormatError(path_ + ": line 1: column " + name + ": missing from the header" +
                      (!kind.empty() && kind != kind_ ? "; this is " + kind : ""));
  }
  return column;
}

bool CsvReader::Next(std::vector<std::string>* fields) {
  if (file_ == nullptr) return false;
  do {
    const LineRead read = ReadTextLine(file_, &buffer_, kMaxLineBytes);
    if (read == LineRead::kEnd) {
      // Kept open at its end, so that Seek can go back.
      if (std::ferror(file_) != 0) {
        throw IoError(path_ + ": read error after line " + std::to_string(line_));
      }
      return false;
    }
    ++line_;
    if (read == LineRead::kTooLong || read == LineRead::kNulByte) {
      throw FormatError(Refused(path_, line_, read));
    }
  } while (buffer_.empty());  // blank lines carry no row
  SplitFields(buffer_, fields);
  if (fields->size() != header_.size()) {
    throw FormatError(path_ + ": line " + std::to_string(line_) + ": expected " +
                      std::to_string(header_.size()) +
                      " fields as in the header, got " +
                      std::to_string(fields->size()));
  }
  return true;
}

long long CsvReader::Tell() const {
  return file_ == nullptr ? -1 : static_cast<long long>(std::ftell(file_));
}

void CsvReader::Seek(long long offset, int line) {
  if (file_ == nullptr || std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0) {
    throw IoError(path_ + ": cannot seek to line " + std::to_string(line + 1));
  }
  std::clearerr(file_);
  line_ = line;
}

double CsvReader::ParseDouble(const std::string& field,
                              const std::string& column) const {
  const char* begin = field.data();
  const char* end = field.data() + field.size();
  if (begin != end && *begin == '+') ++begin;
  double value = 0.0;
  const auto result = std::from_chars(begin, end, value);
  if (field.empty() || result.ec != std::errc() || result.ptr != end) {
    throw FormatError(path_ + ": line " + std::to_string(line_) + ": column " + column +
                      ": expected a number, got " + Quoted(field));
  }
  if (!std::isfinite(value)) {
    throw FormatError(path_ + ": line " + std::to_string(line_) + ": column " + column +
                      ": expected a finite number, got " + Quoted(field));
  }
  if (std::fabs(value) > kMaxNumberMagnitude) {
    throw FormatError(path_ + ": line " + std::to_string(line_) + ": column " + column +
                      ": a number beyond 1e15 in magnitude, got " + Quoted(field));
  }
  return value;
}

long long CsvReader::ParseInteger(const std::string& field,
                                  const std::string& column) const {
  const char* begin = field.data();
  const char* end = field.data() + field.size();
  if (begin != end && *begin == '+') ++begin;
  long long value = 0;
  const auto result = std::from_chars(begin, end, value);
  if (field.empty() || result.ec != std::errc() || result.ptr != end) {
    throw FormatError(path_ + ": line " + std::to_string(line_) + ": column " + column +
                      ": expected an integer, got " + Quoted(field));
  }
  return value;
}

CsvWriter::CsvWriter(const std::string& path, const std::vector<std::string>& header)
    : path_(path), file_(path), columns_(header.size()), header_(header) {
  WriteRow(header);
  file_.EndHeader();
}

CsvWriter::~CsvWriter() = default;

void CsvWriter::WriteRow(const std::vector<std::string>& fields) {
  if (closed_) throw IoError(path_ + ": write after close");
  if (fields.size() != columns_) {
    throw FormatError(path_ + ": row of " + std::to_string(fields.size()) +
                      " fields, the header has " + std::to_string(columns_));
  }
  line_buffer_.clear();
  for (size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].find_first_of(",\n\r") != std::string::npos) {
      throw FormatError(path_ + ": column " + header_[i] + ": field " +
                        Quoted(fields[i]) + " contains a comma or a line break");
    }
    if (i > 0) line_buffer_ += ',';
    line_buffer_ += fields[i];
  }
  line_buffer_ += '\n';
  file_.Write(line_buffer_);
}

void CsvWriter::Flush() {
  if (!closed_) file_.Flush();
}

void CsvWriter::Close() {
  if (closed_) return;
  closed_ = true;
  file_.Commit();
}

std::string FormatFixed(double value, int decimals) {
  if (std::isnan(value)) return std::string();
  char text[64];
  const int n = std::snprintf(text, sizeof(text), "%.*f", decimals, value);
  if (n < 0 || n >= static_cast<int>(sizeof(text))) {
    // Beyond 1e40 or so: not a length or an angle, but still a number.
    std::string big(static_cast<size_t>(std::max(n, 0)) + 1, '\0');
    std::snprintf(big.data(), big.size(), "%.*f", decimals, value);
    big.pop_back();
    return big;
  }
  std::string result(text, static_cast<size_t>(n));
  // "-0.000" says nothing that "0.000" does not.
  if (result[0] == '-' && result.find_first_not_of("-0.") == std::string::npos) {
    result.erase(0, 1);
  }
  return result;
}

}  // namespace retrotrack
