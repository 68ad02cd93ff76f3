#include "modules/core/file_kind.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <set>
#include <vector>

namespace retrotrack {

namespace {

struct FormatKind {
  const char* prefix;  // the format string without its version
  const char* kind;
};

constexpr FormatKind kFormatKinds[] = {
    {"retrotrack.object/", "an object file (JSON)"},
    {"retrotrack.network/", "a network file (JSON)"},
    {"retrotrack.dataset/", "a dataset file (JSON)"},
    {"retrotrack.truth/", "a simulator truth file (JSON)"},
    {"retrotrack.tcp/", "a TCP report (JSON)"},
    {"retrotrack.check/", "a network check (JSON)"},
};

std::set<std::string_view> Columns(std::string_view header) {
  std::set<std::string_view> columns;
  size_t start = 0;
  while (start <= header.size()) {
    size_t end = header.find(',', start);
    if (end == std::string_view::npos) end = header.size();
    std::string_view name = header.substr(start, end - start);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) {
      name.remove_suffix(1);
    }
    columns.insert(name);
    start = end + 1;
  }
  return columns;
}

bool HasAll(const std::set<std::string_view>& columns,
            std::initializer_list<std::string_view> names) {
  return std::all_of(names.begin(), names.end(),
                     [&](std::string_view n) { return columns.count(n) > 0; });
}

// The value of the first "format" key among the bytes, or "".
std::string_view JsonFormat(std::string_view head) {
  const size_t key = head.find("\"format\"");
  if (key == std::string_view::npos) return {};
  size_t i = head.find_first_not_of(" \t\r\n", key + 8);
  if (i == std::string_view::npos || head[i] != ':') return {};
  i = head.find_first_not_of(" \t\r\n", i + 1);
  if (i == std::string_view::npos || head[i] != '"') return {};
  const size_t end = head.find('"', i + 1);
  if (end == std::string_view::npos) return {};
  return head.substr(i + 1, end - i - 1);
}

}  // namespace

std::string FileKindOfFormat(std::string_view format) {
  for (const FormatKind& f : kFormatKinds) {
    if (format.rfind(f.prefix, 0) == 0) return f.kind;
  }
  return "";
}

std::string FileKindOfCsvHeader(std::string_view header) {
  const std::set<std::string_view> columns = Columns(header);
  if (HasAll(columns, {"camera", "frame", "u", "v", "reason"})) {
    return "a rejected-blobs log (CSV)";
  }
  if (HasAll(columns, {"camera", "frame", "u", "v"})) return kDetectionsLogKind;
  if (HasAll(columns, {"frame", "time", "object", "status"})) return kPoseLogKind;
  return "";
}

std::string FileKindOfText(std::string_view head) {
  if (head.size() >= 8 &&
      head.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8)) {
    return "a PNG image";
  }
  if (head.size() >= 4 && (head.substr(0, 4) == std::string_view("II*\0", 4) ||
                           head.substr(0, 4) == std::string_view("MM\0*", 4))) {
    return "a TIFF image";
  }
  if (head.size() >= 3 && head.substr(0, 3) == "\xFF\xD8\xFF") return "a JPEG image";
  if (head.substr(0, 3) == "\xEF\xBB\xBF") head.remove_prefix(3);
  const size_t first = head.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return "";
  if (head[first] == '{' || head[first] == '[') {
    const std::string kind = FileKindOfFormat(JsonFormat(head));
    return kind.empty() ? "a JSON file" : kind;
  }
  if (head.substr(first).rfind("# retrotrack trajectory", 0) == 0) {
    return "a TUM trajectory";
  }
  const size_t end = head.find('\n', first);
  return FileKindOfCsvHeader(head.substr(
      first, end == std::string_view::npos ? head.size() - first : end - first));
}

std::string FileKindOfFile(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) return "";
  std::vector<char> bytes(kFileKindBytes);
  const size_t n = std::fread(bytes.data(), 1, bytes.size(), file.get());
  if (std::ferror(file.get())) return "";
  return FileKindOfText(std::string_view(bytes.data(), n));
}

}  // namespace retrotrack
