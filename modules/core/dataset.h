// Datasets (spec section 4): dataset.json with the cameras, the image path
// pattern and the frames with their tags. Images themselves are read by
// modules/image.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace retrotrack {

class JsonReader;

// A tag value is a string or an integer; both are kept as text with a flag
// so that a rewrite writes the same JSON type.
struct TagValue {
  std::string text;
  bool is_integer = false;

  static TagValue Integer(long long v) { return {std::to_string(v), true}; }
  static TagValue String(std::string s) { return {std::move(s), false}; }
  bool operator==(const TagValue& o) const {
    return text == o.text && is_integer == o.is_integer;
  }
};

using Tags = std::vector<std::pair<std::string, TagValue>>;  // in file order

// "position=1;repeat=1;direction=1" as in the pose log (spec section 7).
std::string TagsToString(const Tags& tags);
// The inverse; values made of digits (with an optional sign) become integers.
Tags TagsFromString(const std::string& text);

// Tags as a JSON object ({"position": 1, "side": "left"}) and back. The reader
// names `source` and `path` in a FormatError for a value that is neither a
// string nor an integer, or a key or value that cannot go into a pose log
// (containing ',', ';', '=' or a line break).
nlohmann::json TagsToJson(const Tags& tags);
Tags TagsFromJson(const nlohmann::json& j, const std::string& source,
                  const std::string& path);

struct FrameInfo {
  int frame = 0;
  double time = 0.0;  // s from the start of the dataset
  Tags tags;
};

struct Dataset {
  std::string root;  // folder holding dataset.json (set by the reader)
  std::string file;  // the dataset.json read (set by the reader)
  std::vector<std::string> cameras;
  std::string images = "{camera}/{frame:06d}.png";
  std::vector<FrameInfo> frames;

  // Path of one image: the pattern with {camera} and {frame} or {frame:0Nd}
  // filled, under root.
  std::string ImagePath(const std::string& camera, int frame) const;
};

// Fills {camera}, {frame} and {frame:0Nd}; throws FormatError for another
// placeholder.
std::string ExpandImagePattern(const std::string& pattern, const std::string& camera,
                               int frame);

Dataset DatasetFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json DatasetToJson(const Dataset& dataset);

// path: a dataset folder or its dataset.json.
Dataset ReadDataset(const std::string& path);
// The same without its frames (`frames` empty): each is checked as
// ReadDataset checks it and handed to on_frame (may be null) in file order
// instead of kept. With DatasetFrameReader, for runs whose memory must not
// grow with the number of frames.
Dataset ReadDatasetHeader(const std::string& path,
                          const std::function<void(const FrameInfo&)>& on_frame);

// The frames of a dataset one at a time, in file order, never holding more
// than one: a few kB however long the dataset. Read the file with
// ReadDatasetHeader first, which checks it whole; a file changed since gives
// IoError.
class DatasetFrameReader {
 public:
  explicit DatasetFrameReader(const std::string& path);  // folder or dataset.json
  ~DatasetFrameReader();
  DatasetFrameReader(const DatasetFrameReader&) = delete;
  DatasetFrameReader& operator=(const DatasetFrameReader&) = delete;

  bool Next(FrameInfo* frame);  // false after the last frame

 private:
  struct Scanner;
  std::unique_ptr<Scanner> scanner_;
  std::unique_ptr<JsonReader> reader_;
  std::string file_;
  std::string text_;  // the current frame's JSON
  FrameInfo previous_;
  size_t count_ = 0;
  bool done_ = false;
};
void WriteDatasetFile(const std::string& path, const Dataset& dataset);

}  // namespace retrotrack
