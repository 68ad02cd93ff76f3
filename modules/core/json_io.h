// Validated access to JSON documents. Every accessor takes the source (file
// name) and a key path ("cameras[2].fx") so that an error names both:
//   "network.json: cameras[2].fx: expected a number, got string".
#pragma once

#include <initializer_list>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "modules/core/rigid.h"

namespace retrotrack {

// Parses a file; IoError if it cannot be read (or is a folder), FormatError
// if it is not JSON, is empty, is larger than kMaxJsonFileBytes or nests
// deeper than kMaxJsonDepth (modules/core/limits.h; both refused before
// parsing).
nlohmann::json ReadJsonFile(const std::string& path);
// The same, keeping the keys of objects in file order (nlohmann::json sorts
// them), for content whose order means something (a dataset's tags).
nlohmann::ordered_json ReadOrderedJsonFile(const std::string& path);
// With nlohmann's parser callback: what it returns false for is left out of
// the document (ReadDataset converts each frame so and drops it). Exceptions
// it throws pass through.
nlohmann::ordered_json ReadOrderedJsonFile(
    const std::string& path, const nlohmann::ordered_json::parser_callback_t& callback);
// Writes with 2-space indentation; IoError on failure.
void WriteJsonFile(const std::string& path, const nlohmann::json& j);
void WriteOrderedJsonFile(const std::string& path, const nlohmann::ordered_json& j);

class JsonReader {
 public:
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  // Throws FormatError("<source>: <path>: <what>").
  [[noreturn]] void Fail(const std::string& path, const std::string& what) const;

  // Checks j["format"] == expected (a string like "retrotrack.object/1").
  void CheckFormat(const nlohmann::json& j, const std::string& expected) const;

  const nlohmann::json& Member(const nlohmann::json& j, const std::string& path,
                               const char* key) const;
  bool Has(const nlohmann::json& j, const char* key) const;

  std::string String(const nlohmann::json& j, const std::string& path) const;
  // A name of a camera, object, target or tile: a non-empty string that can go
  // into a CSV field and an "object/target" reference, so without ',', '/',
  // ';', '=', '"', '\\' or control characters, and not "." or "..": camera ids
  // and object names go into paths, which a name cannot escape.
  std::string Name(const nlohmann::json& j, const std::string& path) const;
  double Number(const nlohmann::json& j, const std::string& path) const;  // finite
  long long Integer(const nlohmann::json& j, const std::string& path) const;
  // A frame number: an integer in [0, INT_MAX].
  int FrameNumber(const nlohmann::json& j, const std::string& path) const;
  const nlohmann::json& Array(const nlohmann::json& j, const std::string& path,
                              size_t size = 0) const;  // size 0: any
  const nlohmann::json& Object(const nlohmann::json& j, const std::string& path) const;
  Eigen::Vector3d Vector3(const nlohmann::json& j, const std::string& path) const;
  // {"q": [w,x,y,z], "t": [x,y,z]}; the quaternion must be unit to 1e-6.
  Rigid3d Transform(const nlohmann::json& j, const std::string& path) const;

 private:
  std::string source_;
};

// Key paths for messages: JsonPath("cameras[2]", "fx") is "cameras[2].fx",
// JsonPath("cameras", 2) is "cameras[2]"; an empty parent gives the bare key.
// A key from a file is shown as its Excerpt.
std::string JsonPath(const std::string& parent, const std::string& key);
std::string JsonPath(const std::string& parent, size_t index);

// A value from a file as a message shows it: its first max_bytes bytes
// (whole UTF-8 characters) and "..." when it is longer, so that a name of a
// megabyte does not make a message of a megabyte.
std::string Excerpt(const std::string& text, size_t max_bytes = 64);
// The same of a JSON value's compact text (strings quoted and escaped).
std::string JsonExcerpt(const nlohmann::json& j, size_t max_bytes = 64);

// The members of object j whose keys are not in `known`: the optional keys a
// reader keeps so that a rewrite loses nothing.
nlohmann::json UnknownMembers(const nlohmann::json& j,
                              std::initializer_list<const char*> known);

nlohmann::json TransformToJson(const Rigid3d& T);
nlohmann::json Vector3ToJson(const Eigen::Vector3d& v);

}  // namespace retrotrack
