#include "modules/core/json_io.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include "modules/core/errors.h"
#include "modules/core/file_kind.h"
#include "modules/core/limits.h"
#include "modules/core/output_file.h"
#include "modules/core/provenance.h"

namespace retrotrack {

namespace {

// Tolerance on |q| for quaternions in files (spec section 1: unit).
constexpr double kUnitQuaternionTolerance = 1e-6;

// What a value is, for "expected a number, got ...".
std::string Describe(const nlohmann::json& j) {
  if (j.is_null()) return "null (NaN and infinity are written as null)";
  if (j.is_number_float() && std::isnan(j.get<double>())) return "NaN";
  if (j.is_number_float() && std::isinf(j.get<double>())) return "infinity";
  return j.type_name();
}

// nlohmann's messages start with "[json.exception.parse_error.101] "; the id
// means nothing to a user.
std::string StripExceptionId(const char* what) {
  const char* end = std::strstr(what, "] ");
  return end != nullptr && what[0] == '[' ? std::string(end + 2) : std::string(what);
}

// Checks a JSON file in one pass over it, chunk by chunk, before it is
// parsed: refused unread when it is a folder or larger than
// kMaxJsonFileBytes, refused when it is empty or nests arrays and objects
// deeper than kMaxJsonDepth (nlohmann's parser copes with any depth, but
// copying, comparing or printing a document recurses once per level, and a
// file of "[[[[..." a million deep would overflow the stack). Returns the
// file's first kFileKindBytes, to say what it is when it is not JSON. The
// file is never held whole: a long dataset is parsed from the stream.
// Hashes what it reads into *sha (the provenance of the outputs).
std::string CheckJsonFile(const std::string& path, Sha256* sha,
                          std::int64_t* bytes_read) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw IoError(path + ": is a directory, expected a JSON file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  const auto too_large = [&](std::int64_t bytes) {
    return FormatError(path + ": " + std::to_string(bytes) + " bytes, more than the " +
                       std::to_string(kMaxJsonFileBytes >> 20) +
                       " MiB a JSON file may have: refused unread");
  };
  const auto size = std::filesystem::file_size(path, error);
  if (!error && static_cast<std::int64_t>(size) > kMaxJsonFileBytes) {
    throw too_large(static_cast<std::int64_t>(size));
  }
  // Read in chunks up to the limit: a pipe or a file that grows has no
  // size to trust.
  std::string head;
  std::int64_t bytes = 0;
  bool blank = true;
  int depth = 0;
  int line = 1;
  std::int64_t line_start = 0;  // offset of the line's first byte
  bool in_string = false;
  bool escaped = false;
  std::vector<char> chunk(1 << 16);
  while (in.read(chunk.data(), static_cast<std::streamsize>(chunk.size())) ||
         in.gcount() > 0) {
    const size_t n = static_cast<size_t>(in.gcount());
    sha->Update(chunk.data(), n);
    if (head.size() < kFileKindBytes) {
      head.append(chunk.data(), std::min(n, kFileKindBytes - head.size()));
    }
    for (size_t k = 0; k < n; ++k) {
      const char c = chunk[k];
      const std::int64_t i = bytes + static_cast<std::int64_t>(k);
      if (c != ' ' && c != '\t' && c != '\r' && c != '\n') blank = false;
      if (in_string) {
        if (escaped) {
          escaped = false;
        } else if (c == '\\') {
          escaped = true;
        } else if (c == '"') {
          in_string = false;
        }
        continue;
      }
      if (c == '"') {
        in_string = true;
      } else if (c == '[' || c == '{') {
        if (++depth > kMaxJsonDepth) {
          throw FormatError(path + ": line " + std::to_string(line) + ", column " +
                            std::to_string(i - line_start + 1) +
                            ": arrays and objects nested deeper than " +
                            std::to_string(kMaxJsonDepth));
        }
      } else if (c == ']' || c == '}') {
        --depth;
      } else if (c == '\n') {
        ++line;
        line_start = i + 1;
      }
    }
    bytes += static_cast<std::int64_t>(n);
    if (bytes > kMaxJsonFileBytes) throw too_large(bytes);
  }
  if (in.bad()) throw IoError(path + ": cannot read: " + std::strerror(errno));
  if (blank) throw FormatError(path + ": empty file, expected a JSON document");
  *bytes_read = bytes;
  return head;
}

template <typename Json>
Json ReadJson(const std::string& path,
              const typename Json::parser_callback_t& callback = nullptr) {
  Sha256 sha;
  std::int64_t bytes = 0;
  const std::string head = CheckJsonFile(path, &sha, &bytes);
  RecordInput(path, bytes, sha.Hex());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  try {
    return Json::parse(in, callback);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number beyond a double (1e400).
    // A CSV log or an image given for a JSON file: say what it is rather
    // than where its first bytes stop parsing.
    const std::string kind = FileKindOfText(head);
    if (!kind.empty() && kind.find("JSON") == std::string::npos) {
      throw FormatError(path + ": not valid JSON: this is " + kind);
    }
    throw FormatError(path + ": not valid JSON: " + StripExceptionId(e.what()));
  }
}

template <typename Json>
void WriteJson(const std::string& path, const Json& j) {
  std::string text;
  try {
    // Every document of a retrotrack format says how it was made (spec
    // section 1); one that already carries its provenance keeps it.
    if (j.is_object() && j.contains("format") && !j.contains("provenance")) {
      Json with = j;
      with["provenance"] = ProvenanceJson();
      text = with.dump(2);
    } else {
      text = j.dump(2);
    }
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(path + ": cannot write JSON: " + StripExceptionId(e.what()));
  }
  text += '\n';
  WriteFileAtomically(path, text);
}

}  // namespace

std::string Excerpt(const std::string& text, size_t max_bytes) {
  if (text.size() <= max_bytes) return text;
  // Cut at the start of a UTF-8 character, not inside one.
  size_t end = max_bytes;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  return text.substr(0, end) + "...";
}

std::string JsonExcerpt(const nlohmann::json& j, size_t max_bytes) {
  return Excerpt(j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
                 max_bytes);
}

nlohmann::json ReadJsonFile(const std::string& path) {
  return ReadJson<nlohmann::json>(path);
}

nlohmann::ordered_json ReadOrderedJsonFile(const std::string& path) {
  return ReadJson<nlohmann::ordered_json>(path);
}

nlohmann::ordered_json ReadOrderedJsonFile(
    const std::string& path,
    const nlohmann::ordered_json::parser_callback_t& callback) {
  return ReadJson<nlohmann::ordered_json>(path, callback);
}

void WriteJsonFile(const std::string& path, const nlohmann::json& j) {
  WriteJson(path, j);
}

void WriteOrderedJsonFile(const std::string& path, const nlohmann::ordered_json& j) {
  WriteJson(path, j);
}

std::string JsonPath(const std::string& parent, const std::string& key) {
  const std::string shown = Excerpt(key);
  return parent.empty() ? shown : parent + "." + shown;
}

std::string JsonPath(const std::string& parent, size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

void JsonReader::Fail(const std::string& path, const std::string& what) const {
  if (path.empty()) throw FormatError(source_ + ": " + what);
  throw FormatError(source_ + ": " + path + ": " + what);
}

void JsonReader::CheckFormat(const nlohmann::json& j,
                             const std::string& expected) const {
  if (!j.is_object()) Fail("", "expected a JSON object, got " + Describe(j));
  if (!j.contains("format")) {
    Fail("format", "missing key (expected \"" + expected + "\")");
  }
  const std::string format = String(j.at("format"), "format");
  if (format != expected) {
    const std::string kind = FileKindOfFormat(format);
    const std::string wanted = FileKindOfFormat(expected);
    if (!kind.empty() && !wanted.empty() && kind != wanted) {
      Fail("format", "this is " + kind + " (\"" + format + "\"), not " + wanted +
                         " (\"" + expected + "\")");
    }
    Fail("format", "unknown format " + JsonExcerpt(j.at("format")) + " (expected \"" +
                       expected + "\")");
  }
}

const nlohmann::json& JsonReader::Member(const nlohmann::json& j,
                                         const std::string& path,
                                         const char* key) const {
  if (!j.is_object()) Fail(path, "expected an object, got " + Describe(j));
  const auto it = j.find(key);
  if (it == j.end()) Fail(JsonPath(path, key), "missing key");
  return *it;
}

bool JsonReader::Has(const nlohmann::json& j, const char* key) const {
  return j.is_object() && j.contains(key);
}

std::string JsonReader::String(const nlohmann::json& j, const std::string& path) const {
  if (!j.is_string()) Fail(path, "expected a string, got " + Describe(j));
  return j.get<std::string>();
}

std::string JsonReader::Name(const nlohmann::json& j, const std::string& path) const {
  const std::string name = String(j, path);
  if (name.empty()) Fail(path, "empty name");
  if (name.size() > kMaxNameBytes) {
    Fail(path, "name " + JsonExcerpt(j) + " of " + std::to_string(name.size()) +
                   " bytes, more than the " + std::to_string(kMaxNameBytes) +
                   " a name may have");
  }
  if (name == "." || name == "..") {
    // Camera ids and object names go into paths ("{camera}/..."): a name
    // that leaves its folder is refused like a name with '/'.
    Fail(path,
         "name " + JsonExcerpt(j) + " is a path component, which names may not be");
  }
  for (const char c : name) {
    if (static_cast<unsigned char>(c) < 0x20) {
      Fail(path, "name " + JsonExcerpt(j) + " contains a control character");
    }
    if (std::strchr(",/;=\"\\", c) != nullptr) {
      Fail(path, "name " + JsonExcerpt(j) + " contains '" + std::string(1, c) +
                     "', which names may not contain");
    }
  }
  return name;
}

double JsonReader::Number(const nlohmann::json& j, const std::string& path) const {
  if (!j.is_number()) Fail(path, "expected a number, got " + Describe(j));
  const double value = j.get<double>();
  if (!std::isfinite(value)) Fail(path, "expected a finite number, got " + Describe(j));
  if (std::fabs(value) > kMaxNumberMagnitude) {
    Fail(path, "a number beyond 1e15 in magnitude, got " + Describe(j));
  }
  return value;
}

long long JsonReader::Integer(const nlohmann::json& j, const std::string& path) const {
  if (j.is_number_integer() && !j.is_number_unsigned()) return j.get<long long>();
  if (j.is_number_unsigned()) {
    const auto value = j.get<unsigned long long>();
    if (value >
        static_cast<unsigned long long>(std::numeric_limits<long long>::max())) {
      Fail(path, "integer out of range");
    }
    return static_cast<long long>(value);
  }
  if (j.is_number_float()) {
    // 3.0 is accepted as 3: some writers print every number as a float.
    const double value = j.get<double>();
    if (std::isfinite(value) && value == std::floor(value) && std::fabs(value) < 9e15) {
      return static_cast<long long>(value);
    }
    Fail(path, "expected an integer, got " + JsonExcerpt(j));
  }
  Fail(path, "expected an integer, got " + Describe(j));
}

int JsonReader::FrameNumber(const nlohmann::json& j, const std::string& path) const {
  const long long number = Integer(j, path);
  if (number < 0 || number > std::numeric_limits<int>::max()) {
    Fail(path, "expected a non-negative frame number, got " + std::to_string(number));
  }
  return static_cast<int>(number);
}

const nlohmann::json& JsonReader::Array(const nlohmann::json& j,
                                        const std::string& path, size_t size) const {
  if (!j.is_array()) Fail(path, "expected an array, got " + Describe(j));
  if (size != 0 && j.size() != size) {
    Fail(path, "expected an array of " + std::to_string(size) + " values, got " +
                   std::to_string(j.size()));
  }
  return j;
}

const nlohmann::json& JsonReader::Object(const nlohmann::json& j,
                                         const std::string& path) const {
  if (!j.is_object()) Fail(path, "expected an object, got " + Describe(j));
  return j;
}

Eigen::Vector3d JsonReader::Vector3(const nlohmann::json& j,
                                    const std::string& path) const {
  Array(j, path, 3);
  Eigen::Vector3d v;
  for (size_t i = 0; i < 3; ++i) v[i] = Number(j[i], JsonPath(path, i));
  return v;
}

Rigid3d JsonReader::Transform(const nlohmann::json& j, const std::string& path) const {
  Object(j, path);
  const std::string q_path = JsonPath(path, "q");
  const nlohmann::json& q_json = Array(Member(j, path, "q"), q_path, 4);
  double q[4];
  for (size_t i = 0; i < 4; ++i) q[i] = Number(q_json[i], JsonPath(q_path, i));
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::fabs(norm - 1.0) <= kUnitQuaternionTolerance)) {
    std::ostringstream what;
    what.precision(10);
    what << "quaternion [w, x, y, z] is not unit (|q| = " << norm << ")";
    Fail(q_path, what.str());
  }
  const Eigen::Vector3d t = Vector3(Member(j, path, "t"), JsonPath(path, "t"));
  return Rigid3d(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), t);
}

nlohmann::json UnknownMembers(const nlohmann::json& j,
                              std::initializer_list<const char*> known) {
  nlohmann::json extra = nlohmann::json::object();
  if (!j.is_object()) return extra;
  for (const auto& [key, value] : j.items()) {
    // The provenance is of the file read, not of what is written from it.
    bool is_known = key == "provenance";
    for (const char* k : known) is_known = is_known || key == k;
    if (!is_known) extra[key] = value;
  }
  return extra;
}

nlohmann::json TransformToJson(const Rigid3d& T) {
  const Eigen::Quaterniond q = CanonicalQuaternion(T.rotation);
  return {{"q", {q.w(), q.x(), q.y(), q.z()}}, {"t", Vector3ToJson(T.translation)}};
}

nlohmann::json Vector3ToJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace retrotrack
