#include "modules/core/object.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "modules/core/json_io.h"
#include "modules/core/limits.h"

namespace retrotrack {

namespace {

constexpr char kObjectFormat[] = "retrotrack.object/1";

// A disc normal further than this from unit length is a mistake in the file
// rather than rounding in its printed digits; closer ones are normalised.
constexpr double kNormalTolerance = 1e-3;

// "family:id" with a non-empty family and a non-negative decimal id. Returns
// the id, or -1 when the code is malformed.
int ParseTileId(const std::string& code, std::string* family) {
  const size_t colon = code.find(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == code.size()) return -1;
  const char* begin = code.data() + colon + 1;
  const char* end = code.data() + code.size();
  int id = -1;
  const auto result = std::from_chars(begin, end, id);
  if (result.ec != std::errc() || result.ptr != end || id < 0) return -1;
  if (family != nullptr) *family = code.substr(0, colon);
  return id;
}

std::string ShapeName(TargetShape shape) {
  return shape == TargetShape::kSphere ? "sphere" : "disc";
}

}  // namespace

std::string Tile::Family() const {
  std::string family;
  return ParseTileId(code, &family) < 0 ? std::string() : family;
}

int Tile::Id() const { return ParseTileId(code, nullptr); }

int ObjectModel::FindTarget(const std::string& target_name) const {
  for (size_t i = 0; i < targets.size(); ++i) {
    if (targets[i].name == target_name) return static_cast<int>(i);
  }
  return -1;
}

const Feature* ObjectModel::FindFeature(const std::string& feature_name) const {
  const auto it = features.find(feature_name);
  return it == features.end() ? nullptr : &it->second;
}

ObjectModel ObjectFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonReader r(source);
  r.CheckFormat(j, kObjectFormat);
  ObjectModel object;
  object.name = r.Name(r.Member(j, "", "name"), "name");

  // The object's default for its targets' sigma_mm (spec section 2).
  const auto read_sigma = [&](const nlohmann::json& node, const std::string& path,
                              double fallback) {
    if (!r.Has(node, "sigma_mm")) return fallback;
    const double sigma = r.Number(node.at("sigma_mm"), JsonPath(path, "sigma_mm"));
    if (!(sigma >= 0)) {
      std::ostringstream what;
      what << "sigma_mm must be zero or positive, got " << sigma;
      r.Fail(JsonPath(path, "sigma_mm"), what.str());
    }
    return sigma;
  };
  const double object_sigma_mm = read_sigma(j, "", 0.0);
  if (r.Has(j, "sigma_mm")) object.sigma_mm = object_sigma_mm;

  std::unordered_map<std::string, size_t> target_index;
  const nlohmann::json& targets = r.Array(r.Member(j, "", "targets"), "targets");
  if (targets.size() > static_cast<size_t>(kMaxTargetsPerObject)) {
    r.Fail("targets", std::to_string(targets.size()) + " targets, more than the " +
                          std::to_string(kMaxTargetsPerObject) + " an object may have");
  }
  for (size_t i = 0; i < targets.size(); ++i) {
    const std::string path = JsonPath("targets", i);
    const nlohmann::json& t = r.Object(targets[i], path);
    Target target;
    target.name = r.Name(r.Member(t, path, "name"), JsonPath(path, "name"));
    const auto [it, inserted] = target_index.emplace(target.name, i);
    if (!inserted) {
      r.Fail(JsonPath(path, "name"), "duplicate target name \"" + target.name +
                                         "\" (also targets[" +
                                         std::to_string(it->second) + "])");
    }
    target.xyz = r.Vector3(r.Member(t, path, "xyz"), JsonPath(path, "xyz"));
    target.diameter_mm =
        r.Number(r.Member(t, path, "diameter"), JsonPath(path, "diameter"));
    if (!(target.diameter_mm > 0)) {
      std::ostringstream what;
      what << "diameter must be positive, got " << target.diameter_mm;
      r.Fail(JsonPath(path, "diameter"), what.str());
    }
    const std::string shape =
        r.String(r.Member(t, path, "shape"), JsonPath(path, "shape"));
    if (shape == "disc") {
      target.shape = TargetShape::kDisc;
    } else if (shape == "sphere") {
      target.shape = TargetShape::kSphere;
    } else {
      r.Fail(JsonPath(path, "shape"), "unknown shape \"" + Excerpt(shape) +
                                          "\" (expected \"disc\" or \"sphere\")");
    }
    // A sphere looks the same from every side; a normal given for one is
    // still checked, so a typo does not pass unnoticed.
    if (target.shape == TargetShape::kDisc || r.Has(t, "normal")) {
      const std::string normal_path = JsonPath(path, "normal");
      const Eigen::Vector3d n = r.Vector3(r.Member(t, path, "normal"), normal_path);
      if (!(std::fabs(n.norm() - 1.0) <= kNormalTolerance)) {
        std::ostringstream what;
        what << "normal is not a unit vector (|n| = " << n.norm() << ")";
        r.Fail(normal_path, what.str());
      }
      target.normal = n.normalized();
    }
    target.sigma_mm = read_sigma(t, path, object_sigma_mm);
    object.targets.push_back(std::move(target));
  }

  if (r.Has(j, "tiles")) {
    std::unordered_map<std::string, size_t> code_index;
    const nlohmann::json& tiles = r.Array(j.at("tiles"), "tiles");
    if (tiles.size() > static_cast<size_t>(kMaxTilesPerObject)) {
      r.Fail("tiles", std::to_string(tiles.size()) + " tiles, more than the " +
                          std::to_string(kMaxTilesPerObject) + " an object may have");
    }
    for (size_t i = 0; i < tiles.size(); ++i) {
      const std::string path = JsonPath("tiles", i);
      const nlohmann::json& t = r.Object(tiles[i], path);
      Tile tile;
      tile.code = r.String(r.Member(t, path, "code"), JsonPath(path, "code"));
      if (ParseTileId(tile.code, nullptr) < 0) {
        r.Fail(JsonPath(path, "code"), "malformed code \"" + Excerpt(tile.code) +
                                           "\" (expected \"family:integer\")");
      }
      const auto [it, inserted] = code_index.emplace(tile.code, i);
      if (!inserted) {
        r.Fail(JsonPath(path, "code"), "duplicate code \"" + Excerpt(tile.code) +
                                           "\" (also tiles[" +
                                           std::to_string(it->second) + "])");
      }
      const std::string targets_path = JsonPath(path, "targets");
      const nlohmann::json& names = r.Array(r.Member(t, path, "targets"), targets_path);
      if (names.empty()) r.Fail(targets_path, "a tile needs at least one target");
      for (size_t k = 0; k < names.size(); ++k) {
        const std::string name_path = JsonPath(targets_path, k);
        const std::string name = r.String(names[k], name_path);
        if (target_index.count(name) == 0) {
          r.Fail(name_path, "names a missing target \"" + Excerpt(name) + "\"");
        }
        tile.targets.push_back(name);
      }
      object.tiles.push_back(std::move(tile));
    }
  }

  if (r.Has(j, "features")) {
    const nlohmann::json& features = r.Object(j.at("features"), "features");
    for (const auto& [name, value] : features.items()) {
      const std::string path = JsonPath("features", name);
      r.Object(value, path);
      Feature feature;
      feature.xyz = r.Vector3(r.Member(value, path, "xyz"), JsonPath(path, "xyz"));
      if (r.Has(value, "radius")) {
        const double radius = r.Number(value.at("radius"), JsonPath(path, "radius"));
        if (!(radius > 0)) {
          std::ostringstream what;
          what << "radius must be positive, got " << radius;
          r.Fail(JsonPath(path, "radius"), what.str());
        }
        feature.radius_mm = radius;
      }
      object.features.emplace(name, feature);
    }
  }
  if (r.Has(j, "body")) {
    const nlohmann::json& body = r.Object(j.at("body"), "body");
    BodyBox box;
    box.box_min = r.Vector3(r.Member(body, "body", "box_min"), "body.box_min");
    box.box_max = r.Vector3(r.Member(body, "body", "box_max"), "body.box_max");
    if (!(box.box_min.array() < box.box_max.array()).all()) {
      r.Fail("body.box_max", "must exceed box_min on every axis");
    }
    object.body = box;
  }
  return object;
}

nlohmann::json ObjectToJson(const ObjectModel& object) {
  nlohmann::json targets = nlohmann::json::array();
  for (const Target& target : object.targets) {
    nlohmann::json t = {{"name", target.name},
                        {"xyz", Vector3ToJson(target.xyz)},
                        {"diameter", target.diameter_mm},
                        {"shape", ShapeName(target.shape)}};
    if (target.shape == TargetShape::kDisc) t["normal"] = Vector3ToJson(target.normal);
    if (target.sigma_mm != object.sigma_mm.value_or(0.0))
      t["sigma_mm"] = target.sigma_mm;
    targets.push_back(std::move(t));
  }
  nlohmann::json tiles = nlohmann::json::array();
  for (const Tile& tile : object.tiles) {
    tiles.push_back({{"code", tile.code}, {"targets", tile.targets}});
  }
  nlohmann::json features = nlohmann::json::object();
  for (const auto& [name, feature] : object.features) {
    nlohmann::json f = {{"xyz", Vector3ToJson(feature.xyz)}};
    if (feature.radius_mm) f["radius"] = *feature.radius_mm;
    features[name] = std::move(f);
  }
  nlohmann::json j = {{"format", kObjectFormat},
                      {"name", object.name},
                      {"targets", std::move(targets)},
                      {"tiles", std::move(tiles)},
                      {"features", std::move(features)}};
  if (object.sigma_mm) j["sigma_mm"] = *object.sigma_mm;
  if (object.body) {
    j["body"] = {{"box_min", Vector3ToJson(object.body->box_min)},
                 {"box_max", Vector3ToJson(object.body->box_max)}};
  }
  return j;
}

ObjectModel ReadObjectFile(const std::string& path) {
  return ObjectFromJson(ReadJsonFile(path), path);
}

void WriteObjectFile(const std::string& path, const ObjectModel& object) {
  WriteJsonFile(path, ObjectToJson(object));
}

bool BodyBox::Blocks(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                     double shrink_mm) const {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector3d d = p1 - p0;
  for (int k = 0; k < 3; ++k) {
    const double lo = box_min[k] + shrink_mm, hi = box_max[k] - shrink_mm;
    if (std::abs(d[k]) < 1e-12) {
      if (p0[k] < lo || p0[k] > hi) return false;
      continue;
    }
    double a = (lo - p0[k]) / d[k], b = (hi - p0[k]) / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return t1 > 1e-9 && t0 < 1 - 1e-9;
}

}  // namespace retrotrack
