#include "modules/core/csv.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "modules/core/errors.h"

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

// Reads one line without its "\n" or "\r\n"; false at the end of the file.
bool ReadLine(std::FILE* file, std::string* line) {
  line->clear();
  char chunk[4096];
  bool any = false;
  while (std::fgets(chunk, sizeof(chunk), file) != nullptr) {
    any = true;
    *line += chunk;
    if (line->back() == '\n') break;
  }
  while (!line->empty() && (line->back() == '\n' || line->back() == '\r')) {
    line->pop_back();
  }
  return any;
}

// A field in quotes for a message, line breaks shown as \n and \r.
std::string Quoted(const std::string& field) {
  std::string quoted = "\"";
  for (const char c : field) {
    if (c == '\n') {
      quoted += "\\n";
    } else if (c == '\r') {
      quoted += "\\r";
    } else {
      quoted += c;
    }
  }
  return quoted + "\"";
}

}  // namespace

CsvReader::CsvReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throw IoError(path + ": cannot open: " + std::strerror(errno));
  // The header is the first line; a UTF-8 byte order mark before it is
  // dropped (spreadsheet programs write one).
  const bool got_header = ReadLine(file_, &buffer_);
  line_ = 1;
  if (got_header && buffer_.compare(0, 3, "\xEF\xBB\xBF") == 0) buffer_.erase(0, 3);
  if (!got_header || buffer_.empty()) {
    std::fclose(file_);
    file_ = nullptr;
    throw FormatError(path + ": line 1: expected a header line");
  }
  SplitFields(buffer_, &header_);
  for (size_t i = 0; i < header_.size(); ++i) {
    for (size_t k = 0; k < i; ++k) {
      if (header_[k] == header_[i]) {
        std::fclose(file_);
        file_ = nullptr;
        throw FormatError(path + ": line 1: column " + header_[i] +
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
    throw FormatError(path_ + ": line 1: column " + name + ": missing from the header");
  }
  return column;
}

bool CsvReader::Next(std::vector<std::string>* fields) {
  if (file_ == nullptr) return false;
  do {
    if (!ReadLine(file_, &buffer_)) {
      // Kept open at its end, so that Seek can go back.
      if (std::ferror(file_) != 0) {
        throw IoError(path_ + ": read error after line " + std::to_string(line_));
      }
      return false;
    }
    ++line_;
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
    : path_(path), columns_(header.size()), header_(header) {
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    throw IoError(path + ": cannot create: " + std::strerror(errno));
  }
  try {
    WriteRow(header);
  } catch (...) {
    std::fclose(file_);
    file_ = nullptr;
    throw;
  }
}

CsvWriter::~CsvWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void CsvWriter::WriteRow(const std::vector<std::string>& fields) {
  if (file_ == nullptr) throw IoError(path_ + ": write after close");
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
  if (std::fwrite(line_buffer_.data(), 1, line_buffer_.size(), file_) !=
      line_buffer_.size()) {
    throw IoError(path_ + ": cannot write: " + std::strerror(errno));
  }
}

void CsvWriter::Flush() {
  if (file_ != nullptr && std::fflush(file_) != 0) {
    throw IoError(path_ + ": cannot write: " + std::strerror(errno));
  }
}

void CsvWriter::Close() {
  if (file_ == nullptr) return;
  const bool write_error = std::ferror(file_) != 0;
  const bool close_error = std::fclose(file_) != 0;
  file_ = nullptr;
  if (write_error || close_error) {
    throw IoError(path_ + ": cannot write: " + std::strerror(errno));
  }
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
