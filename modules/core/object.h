// Object files (spec section 2): a rigid constellation of targets in its own
// frame, the coded tiles that name them, and named geometric features.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

namespace retrotrack {

enum class TargetShape { kDisc, kSphere };

struct Target {
  std::string name;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // object frame, mm
  double diameter_mm = 0.0;
  TargetShape shape = TargetShape::kDisc;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // discs: unit, facing side
  // Standard deviation of each coordinate of xyz (mm): the target's own
  // `sigma_mm`, else the object's, else 0 (taken as exact).
  double sigma_mm = 0.0;
};

struct Tile {
  std::string code;                  // "family:id", e.g. "dot4:7"
  std::vector<std::string> targets;  // names of targets in the object

  std::string Family() const;  // text before ':'
  int Id() const;              // number after ':'
};

struct Feature {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::optional<double> radius_mm;
};

// The solid part of an object as a box in its frame (optional key "body":
// {"box_min": [x, y, z], "box_max": [x, y, z]}, mm). The simulator uses it to
// hide targets behind objects; estimators do not need it.
struct BodyBox {
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d box_max = Eigen::Vector3d::Zero();

  // Does the open segment p0 -> p1 (object frame) pass through the box
  // shrunk by `shrink_mm` on every side? (Slab test; shrinking keeps points
  // on the faces, such as the object's own targets, outside.)
  bool Blocks(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
              double shrink_mm) const;
};

struct ObjectModel {
  std::string name;
  std::optional<BodyBox> body;
  std::optional<double> sigma_mm;  // the file's default for its targets
  std::vector<Target> targets;
  std::vector<Tile> tiles;
  std::map<std::string, Feature> features;

  // Index of a target by name, or -1.
  int FindTarget(const std::string& target_name) const;
  const Feature* FindFeature(const std::string& feature_name) const;
};

// Parse and validate. `source` names the file in error messages. Throws
// FormatError naming the source and the key: unknown format, missing key,
// wrong type, NaN, non-unit normal, duplicate target names, duplicate codes,
// a tile naming a missing target, a malformed code.
ObjectModel ObjectFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json ObjectToJson(const ObjectModel& object);

ObjectModel ReadObjectFile(const std::string& path);
void WriteObjectFile(const std::string& path, const ObjectModel& object);

}  // namespace retrotrack
