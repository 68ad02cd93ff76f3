#include "modules/core/dataset.h"

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "modules/core/errors.h"
#include "modules/core/json_io.h"
#include "modules/core/limits.h"

namespace retrotrack {

namespace {

constexpr char kDatasetFormat[] = "retrotrack.dataset/1";
constexpr int kMaxFrameDigits = 20;

// Tag keys and values go into a pose log field as "key=value;key=value".
bool IsTagText(const std::string& text) {
  for (const char c : text) {
    if (std::strchr(",;=", c) != nullptr || static_cast<unsigned char>(c) < 0x20) {
      return false;
    }
  }
  return true;
}

// Digits with an optional leading '-'; false also when out of range.
bool ParseTagInteger(const std::string& text, long long* value) {
  const size_t digits = !text.empty() && text[0] == '-' ? 1 : 0;
  if (text.size() == digits) return false;
  for (size_t i = digits; i < text.size(); ++i) {
    if (text[i] < '0' || text[i] > '9') return false;
  }
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

template <typename Json>
Json TagsToJsonT(const Tags& tags) {
  Json j = Json::object();
  for (const auto& [key, value] : tags) {
    long long integer = 0;
    if (value.is_integer && ParseTagInteger(value.text, &integer)) {
      j[key] = integer;
    } else {
      j[key] = value.text;
    }
  }
  return j;
}

template <typename Json>
Json DatasetToJsonT(const Dataset& dataset) {
  Json frames = Json::array();
  for (const FrameInfo& frame : dataset.frames) {
    Json f = Json::object();
    f["frame"] = frame.frame;
    f["time"] = frame.time;
    f["tags"] = TagsToJsonT<Json>(frame.tags);
    frames.push_back(std::move(f));
  }
  Json j = Json::object();
  j["format"] = kDatasetFormat;
  j["cameras"] = dataset.cameras;
  j["images"] = dataset.images;
  j["frames"] = std::move(frames);
  return j;
}

// Checks a pattern when the dataset is read, so that a bad one is reported
// with the file and key instead of on the first image.
void CheckImagePattern(const JsonReader& r, const std::string& pattern,
                       const std::vector<std::string>& cameras) {
  std::string first, next_frame, next_camera;
  try {
    first = ExpandImagePattern(pattern, cameras[0], 0);
    next_frame = ExpandImagePattern(pattern, cameras[0], 1);
    if (cameras.size() > 1) next_camera = ExpandImagePattern(pattern, cameras[1], 0);
  } catch (const FormatError& e) {
    r.Fail("images", e.what());
  }
  if (next_frame == first) {
    r.Fail("images", "image pattern \"" + Excerpt(pattern) +
                         "\" has no {frame} placeholder: every frame would read the "
                         "same image");
  }
  if (cameras.size() > 1 && next_camera == first) {
    r.Fail("images", "image pattern \"" + Excerpt(pattern) +
                         "\" has no {camera} placeholder: every camera would read "
                         "the same image");
  }
}

}  // namespace

std::string TagsToString(const Tags& tags) {
  std::string text;
  for (const auto& [key, value] : tags) {
    if (!text.empty()) text += ';';
    text += key;
    text += '=';
    text += value.text;
  }
  return text;
}

Tags TagsFromString(const std::string& text) {
  Tags tags;
  size_t begin = 0;
  while (begin < text.size()) {
    size_t end = text.find(';', begin);
    if (end == std::string::npos) end = text.size();
    const std::string pair = text.substr(begin, end - begin);
    const size_t eq = pair.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw FormatError("tag \"" + pair + "\" is not key=value");
    }
    const std::string value = pair.substr(eq + 1);
    long long integer = 0;
    tags.emplace_back(pair.substr(0, eq), ParseTagInteger(value, &integer)
                                              ? TagValue::Integer(integer)
                                              : TagValue::String(value));
    begin = end + 1;
  }
  return tags;
}

nlohmann::json TagsToJson(const Tags& tags) {
  return TagsToJsonT<nlohmann::json>(tags);
}

Tags TagsFromJson(const nlohmann::json& j, const std::string& source,
                  const std::string& path) {
  const JsonReader r(source);
  r.Object(j, path);
  Tags tags;
  for (const auto& [key, value] : j.items()) {
    const std::string key_path = JsonPath(path, key);
    if (key.empty() || !IsTagText(key)) {
      r.Fail(key_path,
             "a tag key must be non-empty, without ',', ';', '=' or line breaks");
    }
    if (value.is_number_integer()) {
      tags.emplace_back(key, TagValue::Integer(r.Integer(value, key_path)));
    } else if (value.is_string()) {
      const std::string text = value.get<std::string>();
      if (!IsTagText(text)) {
        r.Fail(key_path, "a tag value may not contain ',', ';', '=' or line breaks");
      }
      tags.emplace_back(key, TagValue::String(text));
    } else {
      r.Fail(key_path, "expected a string or an integer, got " + JsonExcerpt(value));
    }
  }
  return tags;
}

std::string Dataset::ImagePath(const std::string& camera, int frame) const {
  const std::string relative = ExpandImagePattern(images, camera, frame);
  return root.empty() ? relative : root + "/" + relative;
}

std::string ExpandImagePattern(const std::string& pattern, const std::string& camera,
                               int frame) {
  std::string out;
  out.reserve(pattern.size() + camera.size() + 8);
  for (size_t i = 0; i < pattern.size(); ++i) {
    const char c = pattern[i];
    if (c == '}') {
      throw FormatError("image pattern \"" + Excerpt(pattern) + "\": '}' without '{'");
    }
    if (c != '{') {
      out += c;
      continue;
    }
    const size_t close = pattern.find('}', i);
    if (close == std::string::npos) {
      throw FormatError("image pattern \"" + Excerpt(pattern) + "\": '{' without '}'");
    }
    const std::string name = pattern.substr(i + 1, close - i - 1);
    if (name == "camera") {
      out += camera;
    } else if (name == "frame") {
      out += std::to_string(frame);
    } else {
      // {frame:0Nd}: the frame number zero-padded to N digits.
      const bool padded =
          name.size() >= 9 && name.compare(0, 7, "frame:0") == 0 && name.back() == 'd';
      int width = 0;
      if (padded) {
        const char* end = name.data() + name.size() - 1;
        const auto result = std::from_chars(name.data() + 7, end, width);
        if (result.ec != std::errc() || result.ptr != end) width = 0;
      }
      if (width < 1 || width > kMaxFrameDigits) {
        throw FormatError("image pattern \"" + Excerpt(pattern) +
                          "\": unknown placeholder {" + Excerpt(name) +
                          "} (expected {camera}, {frame} or {frame:0Nd})");
      }
      char digits[32];
      std::snprintf(digits, sizeof(digits), "%0*d", width, frame);
      out += digits;
    }
    i = close;
  }
  return out;
}

namespace {

// frames[i] of a dataset file; `previous`: frames[i - 1], or null.
FrameInfo ParseFrameInfo(const JsonReader& r, const nlohmann::json& value, size_t i,
                         const std::string& source, const FrameInfo* previous) {
  const std::string path = JsonPath("frames", i);
  const nlohmann::json& f = r.Object(value, path);
  FrameInfo frame;
  const std::string frame_path = JsonPath(path, "frame");
  frame.frame = r.FrameNumber(r.Member(f, path, "frame"), frame_path);
  if (previous != nullptr && frame.frame <= previous->frame) {
    r.Fail(frame_path, "frames must be strictly increasing: frame " +
                           std::to_string(frame.frame) + " after frame " +
                           std::to_string(previous->frame));
  }
  frame.time = r.Number(r.Member(f, path, "time"), JsonPath(path, "time"));
  if (r.Has(f, "tags")) {
    frame.tags = TagsFromJson(f.at("tags"), source, JsonPath(path, "tags"));
  }
  return frame;
}

// frames[i] of a dataset file, appended to `frames` (which hold frames[0..i)).
void AddFrame(const JsonReader& r, const nlohmann::json& value, size_t i,
              const std::string& source, std::vector<FrameInfo>* frames) {
  frames->push_back(
      ParseFrameInfo(r, value, i, source, frames->empty() ? nullptr : &frames->back()));
}

// The tags of `frame` in the order `in_file` (the frame's object as read, in
// file order) has them: pose logs repeat them as "position=1;repeat=1;...".
void TagsInFileOrder(const nlohmann::ordered_json& in_file, FrameInfo* frame) {
  if (!in_file.is_object() || !in_file.contains("tags")) return;
  const nlohmann::ordered_json& tags_in_file = in_file.at("tags");
  if (!tags_in_file.is_object()) return;
  Tags& tags = frame->tags;
  Tags ordered;
  ordered.reserve(tags.size());
  for (const auto& item : tags_in_file.items()) {
    for (auto& tag : tags) {
      if (tag.first == item.key()) ordered.push_back(std::move(tag));
    }
  }
  tags = std::move(ordered);
}

}  // namespace

Dataset DatasetFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonReader r(source);
  r.CheckFormat(j, kDatasetFormat);
  Dataset dataset;

  const nlohmann::json& cameras = r.Array(r.Member(j, "", "cameras"), "cameras");
  if (cameras.empty()) r.Fail("cameras", "expected at least one camera");
  if (cameras.size() > static_cast<size_t>(kMaxCameras)) {
    r.Fail("cameras", std::to_string(cameras.size()) + " cameras, more than the " +
                          std::to_string(kMaxCameras) + " a dataset may have");
  }
  std::unordered_map<std::string, size_t> camera_index;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string path = JsonPath("cameras", i);
    const std::string camera = r.Name(cameras[i], path);
    const auto [it, inserted] = camera_index.emplace(camera, i);
    if (!inserted) {
      r.Fail(path, "duplicate camera \"" + camera + "\" (also cameras[" +
                       std::to_string(it->second) + "])");
    }
    dataset.cameras.push_back(camera);
  }

  if (r.Has(j, "images")) dataset.images = r.String(j.at("images"), "images");
  CheckImagePattern(r, dataset.images, dataset.cameras);

  const nlohmann::json& frames = r.Array(r.Member(j, "", "frames"), "frames");
  if (frames.size() > static_cast<size_t>(kMaxFrames)) {
    r.Fail("frames", std::to_string(frames.size()) + " frames, more than the " +
                         std::to_string(kMaxFrames) + " a dataset may have");
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    AddFrame(r, frames[i], i, source, &dataset.frames);
  }
  return dataset;
}

nlohmann::json DatasetToJson(const Dataset& dataset) {
  return DatasetToJsonT<nlohmann::json>(dataset);
}

namespace {

// The dataset.json of a dataset folder or file, and the folder.
void DatasetFile(const std::string& path, std::string* file, std::string* root) {
  namespace fs = std::filesystem;
  std::error_code ec;
  *root = path;
  if (fs::is_directory(path, ec)) {
    while (root->size() > 1 && root->back() == '/') root->pop_back();
    *file = *root == "/" ? "/dataset.json" : *root + "/dataset.json";
  } else {
    *file = path;
    *root = fs::path(path).parent_path().string();
    if (root->empty()) *root = ".";
  }
}

// The dataset at `path` without its frames, each frame handed to on_frame
// in file order as soon as the parser has it and dropped from the document,
// so that a long dataset never exists as a JSON tree (about 0.5 kB a frame).
// Parsed in file order so that each frame's tags keep the order they were
// written in.
Dataset ReadDatasetFrames(const std::string& path,
                          const std::function<void(FrameInfo&&)>& on_frame) {
  std::string root, file;
  DatasetFile(path, &file, &root);
  using Ordered = nlohmann::ordered_json;
  const JsonReader r(file);
  FrameInfo previous;
  size_t count = 0;   // elements of "frames"
  std::string error;  // the first element's that is wrong
  std::string key;
  bool in_frames = false;
  int frames_arrays = 0;
  const Ordered::parser_callback_t keep = [&](int depth, Ordered::parse_event_t event,
                                              Ordered& parsed) {
    using Event = Ordered::parse_event_t;
    if (depth == 1 && event == Event::key) {
      key = parsed.get<std::string>();
    } else if (depth == 1 && event == Event::array_start) {
      in_frames = key == "frames";
      // Given twice, the second would be what a JSON reader keeps; refused
      // so that every reader of the file sees the same frames.
      if (in_frames && ++frames_arrays > 1 && error.empty()) {
        error = file + ": frames: given twice";
      }
    } else if (depth == 1 && event == Event::array_end) {
      in_frames = false;
    } else if (in_frames && depth == 2 &&
               (event == Event::object_end || event == Event::array_end ||
                event == Event::value)) {
      // As DatasetFromJson: the count is checked first, then each frame in
      // order; past the first error or the limit they are only counted.
      if (error.empty() && count < static_cast<size_t>(kMaxFrames)) {
        try {
          FrameInfo frame = ParseFrameInfo(r, nlohmann::json(parsed), count, file,
                                           count > 0 ? &previous : nullptr);
          TagsInFileOrder(parsed, &frame);
          previous.frame = frame.frame;
          on_frame(std::move(frame));
        } catch (const FormatError& e) {
          error = e.what();
        }
      }
      ++count;
      return false;
    }
    return true;
  };
  const Ordered rest = ReadOrderedJsonFile(file, keep);
  if (count > static_cast<size_t>(kMaxFrames)) {
    r.Fail("frames", std::to_string(count) + " frames, more than the " +
                         std::to_string(kMaxFrames) + " a dataset may have");
  }
  Dataset dataset = DatasetFromJson(nlohmann::json(rest), file);
  if (!error.empty()) throw FormatError(error);
  dataset.root = root;
  dataset.file = file;
  return dataset;
}

}  // namespace

Dataset ReadDataset(const std::string& path) {
  std::vector<FrameInfo> frames;
  Dataset dataset = ReadDatasetFrames(
      path, [&](FrameInfo&& frame) { frames.push_back(std::move(frame)); });
  dataset.frames = std::move(frames);
  return dataset;
}

Dataset ReadDatasetHeader(const std::string& path,
                          const std::function<void(const FrameInfo&)>& on_frame) {
  return ReadDatasetFrames(path, [&](FrameInfo&& frame) {
    if (on_frame) on_frame(frame);
  });
}

// Reads the top-level object of dataset.json byte by byte (through stdio's
// buffer) only as far as needed: the keys, skipping their values, up to
// "frames", then one element of it at a time, each parsed by nlohmann. The
// file was checked whole by ReadDatasetHeader; what does not fit here is a
// file that changed since.
struct DatasetFrameReader::Scanner {
  std::FILE* file = nullptr;
  std::string path;
  int c = 0;  // the current character, EOF at the end

  void Advance() { c = std::getc(file); }
  void SkipSpace() {
    while (c == ' ' || c == '\t' || c == '\r' || c == '\n') Advance();
  }
  [[noreturn]] void Changed() const {
    throw IoError(path + ": changed while being read (frames)");
  }
  void Expect(char want) {
    SkipSpace();
    if (c != want) Changed();
    Advance();
  }
  // One JSON value from the current character, its text appended to *out
  // (when out is not null).
  void Value(std::string* out) {
    SkipSpace();
    int depth = 0;
    bool in_string = false;
    bool escaped = false;
    do {
      if (c == EOF) Changed();
      const char ch = static_cast<char>(c);
      if (out != nullptr) out->push_back(ch);
      if (in_string) {
        if (escaped) {
          escaped = false;
        } else if (ch == '\\') {
          escaped = true;
        } else if (ch == '"') {
          in_string = false;
        }
      } else if (ch == '"') {
        in_string = true;
      } else if (ch == '[' || ch == '{') {
        ++depth;
      } else if (ch == ']' || ch == '}') {
        --depth;
      }
      Advance();
      if (!in_string && depth == 0) {
        // A scalar runs on to the next delimiter; a string, an array or an
        // object has ended.
        const bool closed = ch == '"' || ch == ']' || ch == '}';
        if (closed || c == ',' || c == ']' || c == '}' || c == ' ' || c == '\t' ||
            c == '\r' || c == '\n' || c == EOF) {
          break;
        }
      }
    } while (true);
  }
};

DatasetFrameReader::DatasetFrameReader(const std::string& path)
    : scanner_(std::make_unique<Scanner>()) {
  std::string root;
  DatasetFile(path, &file_, &root);
  reader_ = std::make_unique<JsonReader>(file_);
  Scanner& s = *scanner_;
  s.path = file_;
  s.file = std::fopen(file_.c_str(), "rb");
  if (s.file == nullptr)
    throw IoError(file_ + ": cannot open: " + std::strerror(errno));
  s.Advance();
  // A UTF-8 byte order mark, which nlohmann's parser skips too.
  if (s.c == 0xEF) {
    s.Advance();
    if (s.c != 0xBB) s.Changed();
    s.Advance();
    if (s.c != 0xBF) s.Changed();
    s.Advance();
  }
  s.Expect('{');
  std::string text;
  while (true) {
    s.SkipSpace();
    if (s.c == '}') {  // no "frames": an empty sequence
      done_ = true;
      return;
    }
    text.clear();
    s.Value(&text);
    std::string key;
    try {
      key = nlohmann::json::parse(text).get<std::string>();
    } catch (const nlohmann::json::exception&) {
      s.Changed();
    }
    s.Expect(':');
    s.SkipSpace();
    if (key == "frames") {
      s.Expect('[');
      s.SkipSpace();
      if (s.c == ']') done_ = true;
      return;
    }
    s.Value(nullptr);
    s.SkipSpace();
    if (s.c == ',') s.Advance();
  }
}

DatasetFrameReader::~DatasetFrameReader() {
  if (scanner_ && scanner_->file != nullptr) std::fclose(scanner_->file);
}

bool DatasetFrameReader::Next(FrameInfo* frame) {
  if (done_) return false;
  Scanner& s = *scanner_;
  text_.clear();
  s.Value(&text_);
  nlohmann::ordered_json parsed;
  try {
    parsed = nlohmann::ordered_json::parse(text_);
  } catch (const nlohmann::json::exception&) {
    s.Changed();
  }
  FrameInfo next = ParseFrameInfo(*reader_, nlohmann::json(parsed), count_, file_,
                                  count_ > 0 ? &previous_ : nullptr);
  TagsInFileOrder(parsed, &next);
  previous_.frame = next.frame;
  *frame = std::move(next);
  ++count_;
  s.SkipSpace();
  if (s.c == ',') {
    s.Advance();
  } else if (s.c == ']') {
    done_ = true;
  } else {
    s.Changed();
  }
  return true;
}

void WriteDatasetFile(const std::string& path, const Dataset& dataset) {
  std::error_code ec;
  const std::string file = std::filesystem::is_directory(path, ec)
                               ? (std::filesystem::path(path) / "dataset.json").string()
                               : path;
  WriteOrderedJsonFile(file, DatasetToJsonT<nlohmann::ordered_json>(dataset));
}

}  // namespace retrotrack
