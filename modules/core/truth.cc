#include "modules/core/truth.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include <nlohmann/json.hpp>

#include "modules/core/errors.h"
#include "modules/core/json_io.h"
#include "modules/core/output_file.h"
#include "modules/core/provenance.h"

namespace retrotrack {

const char* const kImagePointColumns[10] = {
    "camera",      "frame",       "target",      "u",       "v",
    "diameter_px", "centroid_du", "centroid_dv", "peak_dn", "view_angle_deg"};

namespace {

constexpr char kTruthFormat[] = "retrotrack.truth/1";
// image_points rows hold at least the spec's six values.
constexpr size_t kMinImagePointValues = 6;

// A JSON value dumped with indentation, shifted right by `indent` spaces so
// that it nests in a hand-written document. Strings in a dump never hold a
// raw line break, so every '\n' starts a line of the value.
std::string Nested(const nlohmann::json& j, int indent) {
  const std::string text = j.dump(2);
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (const char c : text) {
    out += c;
    if (c == '\n') out.append(static_cast<size_t>(indent), ' ');
  }
  return out;
}

// Writes a JSON string literal (names are restricted, but escaping keeps the
// file valid JSON whatever they hold).
void WriteJsonString(std::FILE* file, const std::string& s) {
  std::fputc('"', file);
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      std::fputc('\\', file);
      std::fputc(c, file);
    } else if (u < 0x20) {
      std::fprintf(file, "\\u%04x", u);
    } else {
      std::fputc(c, file);
    }
  }
  std::fputc('"', file);
}

bool AllFinite(const TruthImagePoint& p) {
  return std::isfinite(p.u) && std::isfinite(p.v) && std::isfinite(p.diameter_px) &&
         std::isfinite(p.centroid_du) && std::isfinite(p.centroid_dv) &&
         std::isfinite(p.peak_dn) && std::isfinite(p.view_angle_deg);
}

// Copies a side file into `file`. Returns false on an I/O error.
bool CopySideFile(std::FILE* side, std::FILE* file) {
  bool ok = std::fflush(side) == 0 && std::fseek(side, 0, SEEK_SET) == 0;
  char buffer[1 << 16];
  while (ok) {
    const size_t n = std::fread(buffer, 1, sizeof(buffer), side);
    if (n > 0 && std::fwrite(buffer, 1, n, file) != n) ok = false;
    if (n < sizeof(buffer)) break;
  }
  return ok && std::ferror(side) == 0;
}

// The end of the document: closes the poses, then copies the image points and
// the faint ones from their side files. Returns false on an I/O error.
bool WriteTail(std::FILE* file, std::FILE* points, std::FILE* faint) {
  std::fputs("\n  ],\n  \"image_point_columns\": [", file);
  for (int i = 0; i < 10; ++i) {
    std::fprintf(file, "%s\"%s\"", i == 0 ? "" : ", ", kImagePointColumns[i]);
  }
  std::fputs("],\n  \"image_points\": [", file);
  bool ok = CopySideFile(points, file);
  std::fputs("\n  ],\n  \"faint_image_points\": [", file);
  ok = CopySideFile(faint, file) && ok;
  std::fputs("\n  ],\n  \"provenance\": ", file);
  std::fputs(Nested(ProvenanceJson(), 2).c_str(), file);
  std::fputs("\n}\n", file);
  return ok && std::ferror(file) == 0;
}

// Writes the tail, closes the files and removes the side files. Returns false
// on an I/O error.
// Ends the document (the main file stays open for its OutputFile to commit
// or keep) and removes the side files.
bool Finish(std::FILE** file, std::FILE** points, const std::string& points_path,
            std::FILE** faint, const std::string& faint_path) {
  if (*file == nullptr) return true;
  bool ok = WriteTail(*file, *points, *faint);
  std::fclose(*points);
  std::fclose(*faint);
  std::remove(points_path.c_str());
  std::remove(faint_path.c_str());
  *file = nullptr;
  *points = nullptr;
  *faint = nullptr;
  return ok;
}

// One image point row, as the spec's array, to a side file.
void WritePointRow(std::FILE* side, const TruthImagePoint& p, bool first) {
  std::fputs(first ? "\n    [" : ",\n    [", side);
  WriteJsonString(side, p.camera);
  std::fprintf(side, ", %d, ", p.frame);
  WriteJsonString(side, p.target);
  std::fprintf(side, ", %.6f, %.6f, %.3f, %.6f, %.6f, %.1f, %.2f]", p.u, p.v,
               p.diameter_px, p.centroid_du, p.centroid_dv, p.peak_dn,
               p.view_angle_deg);
}

}  // namespace

TruthWriter::TruthWriter(const std::string& path, const Network& network,
                         const std::map<std::string, ObjectModel>& objects,
                         const std::optional<TruthTcp>& tcp)
    : path_(path),
      points_path_(path + ".points.tmp"),
      faint_path_(path + ".faint.tmp") {
  nlohmann::json objects_json = nlohmann::json::object();
  for (const auto& [name, object] : objects) {
    if (object.name != name) {
      throw FormatError(path + ": objects." + name + ": object \"" + object.name +
                        "\" filed under another name");
    }
    objects_json[name] = ObjectToJson(object);
  }
  if (tcp) {
    tcp_json_ =
        nlohmann::json{{"tool", tcp->tool}, {"xyz", Vector3ToJson(tcp->xyz)}}.dump();
  }
  const std::string network_json = Nested(NetworkToJson(network), 2);
  const std::string objects_text = Nested(objects_json, 2);

  out_ = std::make_unique<OutputFile>(path);
  file_ = out_->stream();
  points_ = std::fopen(points_path_.c_str(), "w+b");
  faint_ = points_ != nullptr ? std::fopen(faint_path_.c_str(), "w+b") : nullptr;
  if (faint_ == nullptr) {
    const int error = errno;
    const std::string side = points_ == nullptr ? points_path_ : faint_path_;
    if (points_ != nullptr) {
      std::fclose(points_);
      std::remove(points_path_.c_str());
      points_ = nullptr;
    }
    file_ = nullptr;
    out_.reset();
    throw IoError(side + ": cannot create: " + std::strerror(error));
  }
  std::fprintf(file_, "{\n  \"format\": \"%s\",\n", kTruthFormat);
  std::fprintf(file_, "  \"network\": %s,\n", network_json.c_str());
  std::fprintf(file_, "  \"objects\": %s,\n", objects_text.c_str());
  if (!tcp_json_.empty()) std::fprintf(file_, "  \"tcp\": %s,\n", tcp_json_.c_str());
  std::fputs("  \"poses\": [", file_);
}

TruthWriter::~TruthWriter() {
  // A destructor cannot report an error; Close() is the call that does. The
  // document is still finished so that the partial file kept (an interrupted
  // simulation) is readable, with the frames so far.
  Finish(&file_, &points_, points_path_, &faint_, faint_path_);
  out_.reset();
}

void TruthWriter::AddPose(const TruthPose& pose) {
  if (file_ == nullptr) throw IoError(path_ + ": AddPose after Close");
  nlohmann::json T = nlohmann::json::object();
  for (const auto& [name, T_world_object] : pose.T_world_object) {
    if (!T_world_object.rotation.coeffs().allFinite() ||
        !T_world_object.translation.allFinite()) {
      throw FormatError(path_ + ": poses: frame " + std::to_string(pose.frame) + ": " +
                        name + ": non-finite pose");
    }
    T[name] = TransformToJson(T_world_object);
  }
  const nlohmann::json j = {{"frame", pose.frame}, {"T_world_object", std::move(T)}};
  std::fprintf(file_, "%s\n    %s", first_pose_ ? "" : ",", j.dump().c_str());
  first_pose_ = false;
}

void TruthWriter::AddImagePoints(const std::vector<TruthImagePoint>& points) {
  AddRows(points, "image_points", points_, &first_point_);
}

void TruthWriter::AddFaintImagePoints(const std::vector<TruthImagePoint>& points) {
  AddRows(points, "faint_image_points", faint_, &first_faint_);
}

void TruthWriter::AddRows(const std::vector<TruthImagePoint>& points, const char* key,
                          std::FILE* side, bool* first) {
  if (side == nullptr) throw IoError(path_ + ": " + key + " added after Close");
  for (const TruthImagePoint& p : points) {
    if (!AllFinite(p)) {
      throw FormatError(path_ + ": " + key + ": " + p.camera + " frame " +
                        std::to_string(p.frame) + " " + p.target +
                        ": non-finite value");
    }
    WritePointRow(side, p, *first);
    *first = false;
  }
}

void TruthWriter::Close() {
  if (file_ == nullptr) return;
  if (!Finish(&file_, &points_, points_path_, &faint_, faint_path_)) {
    const int error = errno;
    out_.reset();
    throw IoError(path_ + ": cannot write: " + std::strerror(error));
  }
  out_->Commit();
}

Truth ReadTruthFile(const std::string& path) {
  const nlohmann::json j = ReadJsonFile(path);
  const JsonReader r(path);
  r.CheckFormat(j, kTruthFormat);
  Truth truth;
  // Nested documents report their keys under the key they sit in:
  // "truth.json: network: cameras[1].fx: ...".
  truth.network = NetworkFromJson(r.Member(j, "", "network"), path + ": network");
  const nlohmann::json& objects = r.Object(r.Member(j, "", "objects"), "objects");
  for (const auto& [name, value] : objects.items()) {
    const std::string object_path = JsonPath("objects", name);
    ObjectModel object = ObjectFromJson(value, path + ": " + object_path);
    if (object.name != name) {
      r.Fail(JsonPath(object_path, "name"),
             "object \"" + object.name + "\" is filed under \"" + Excerpt(name) + "\"");
    }
    truth.objects.emplace(name, std::move(object));
  }

  const nlohmann::json& poses = r.Array(r.Member(j, "", "poses"), "poses");
  truth.poses.reserve(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string pose_path = JsonPath("poses", i);
    const nlohmann::json& p = r.Object(poses[i], pose_path);
    TruthPose pose;
    const std::string frame_path = JsonPath(pose_path, "frame");
    pose.frame = r.FrameNumber(r.Member(p, pose_path, "frame"), frame_path);
    const std::string T_path = JsonPath(pose_path, "T_world_object");
    const nlohmann::json& T =
        r.Object(r.Member(p, pose_path, "T_world_object"), T_path);
    for (const auto& [name, value] : T.items()) {
      const std::string name_path = JsonPath(T_path, name);
      if (truth.objects.count(name) == 0) {
        r.Fail(name_path, "names an object that is not in objects");
      }
      pose.T_world_object.emplace(name, r.Transform(value, name_path));
    }
    truth.poses.push_back(std::move(pose));
  }

  if (r.Has(j, "tcp")) {
    const nlohmann::json& t = r.Object(j.at("tcp"), "tcp");
    TruthTcp tcp;
    tcp.tool = r.String(r.Member(t, "tcp", "tool"), "tcp.tool");
    tcp.xyz = r.Vector3(r.Member(t, "tcp", "xyz"), "tcp.xyz");
    truth.tcp = tcp;
  }

  // Extras are found by name when the file lists its columns, else by the
  // position this project writes them at.
  size_t extra_index[4] = {6, 7, 8, 9};
  if (r.Has(j, "image_point_columns")) {
    const nlohmann::json& columns =
        r.Array(j.at("image_point_columns"), "image_point_columns");
    for (size_t e = 0; e < 4; ++e) {
      extra_index[e] = std::numeric_limits<size_t>::max();
      for (size_t c = 0; c < columns.size(); ++c) {
        const std::string name =
            r.String(columns[c], JsonPath("image_point_columns", c));
        if (name == kImagePointColumns[6 + e]) extra_index[e] = c;
      }
    }
  }
  auto read_points = [&](const nlohmann::json& rows, const std::string& key,
                         std::vector<TruthImagePoint>* points) {
    points->reserve(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      const std::string row_path = JsonPath(key, i);
      const nlohmann::json& row = r.Array(rows[i], row_path);
      if (row.size() < kMinImagePointValues) {
        r.Fail(row_path,
               "expected at least 6 values [camera, frame, target, u, v, "
               "diameter_px], got " +
                   std::to_string(row.size()));
      }
      TruthImagePoint p;
      p.camera = r.String(row[0], JsonPath(row_path, 0));
      p.frame = r.FrameNumber(row[1], JsonPath(row_path, 1));
      p.target = r.String(row[2], JsonPath(row_path, 2));
      p.u = r.Number(row[3], JsonPath(row_path, 3));
      p.v = r.Number(row[4], JsonPath(row_path, 4));
      p.diameter_px = r.Number(row[5], JsonPath(row_path, 5));
      double* extras[4] = {&p.centroid_du, &p.centroid_dv, &p.peak_dn,
                           &p.view_angle_deg};
      for (size_t e = 0; e < 4; ++e) {
        if (extra_index[e] < row.size()) {
          *extras[e] =
              r.Number(row[extra_index[e]], JsonPath(row_path, extra_index[e]));
        }
      }
      points->push_back(std::move(p));
    }
  };
  read_points(r.Array(r.Member(j, "", "image_points"), "image_points"), "image_points",
              &truth.image_points);
  if (r.Has(j, "faint_image_points")) {
    read_points(r.Array(j.at("faint_image_points"), "faint_image_points"),
                "faint_image_points", &truth.faint_image_points);
  }
  return truth;
}

}  // namespace retrotrack
