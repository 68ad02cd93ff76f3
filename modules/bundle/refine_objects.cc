#include "modules/bundle/refine_objects.h"

#include <cmath>
#include <map>
#include <tuple>

#include <Eigen/Geometry>

#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

namespace {

// A target by NAME or OBJECT:NAME; OptionError otherwise.
std::pair<int, int> FindTarget(const std::string& option, const std::string& spec,
                               const std::vector<ObjectModel>& objects) {
  const size_t colon = spec.find(':');
  std::vector<std::pair<int, int>> found;
  for (size_t o = 0; o < objects.size(); ++o) {
    std::string name = spec;
    if (colon != std::string::npos) {
      if (spec.substr(0, colon) != objects[o].name) continue;
      name = spec.substr(colon + 1);
    }
    const int t = objects[o].FindTarget(name);
    if (t >= 0) found.emplace_back(static_cast<int>(o), t);
  }
  if (found.empty())
    throw OptionError(option + ": no target '" + spec + "' in the objects");
  if (found.size() > 1) {
    throw OptionError(option + ": target '" + spec +
                      "' is in more than one object; write OBJECT:NAME");
  }
  return found.front();
}

using Key = std::tuple<int, double, double, double>;  // object, xyz

}  // namespace

ScaleDistance ScaleDistance::Parse(const std::string& text,
                                   const std::vector<ObjectModel>& objects) {
  const std::string option = "--scale-distance " + text;
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    parts.push_back(text.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != 3 && parts.size() != 4) {
    throw OptionError(option + ": expected A,B,MM or A,B,MM,SIGMA_MM");
  }
  ScaleDistance d;
  d.text = text;
  const auto [oa, a] = FindTarget(option, parts[0], objects);
  const auto [ob, b] = FindTarget(option, parts[1], objects);
  if (oa != ob || a == b) {
    throw OptionError(option + ": expected two different targets of one object");
  }
  d.object = oa;
  d.a = a;
  d.b = b;
  const auto number = [&](const std::string& s, const char* what) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size() || !(v > 0) || !std::isfinite(v)) {
      throw OptionError(option + ": " + what + " must be a positive number, got '" + s +
                        "'");
    }
    return v;
  };
  d.mm = number(parts[2], "the distance");
  if (parts.size() == 4) d.sigma_mm = number(parts[3], "its sigma");
  return d;
}

double ApplyScaleDistance(const ScaleDistance& d, std::vector<ObjectModel>* objects) {
  ObjectModel& object = (*objects)[d.object];
  const double file = (object.targets[d.a].xyz - object.targets[d.b].xyz).norm();
  const double s = d.mm / file;
  for (Target& t : object.targets) t.xyz *= s;
  for (auto& [name, feature] : object.features) feature.xyz *= s;
  if (object.body) {
    object.body->box_min *= s;
    object.body->box_max *= s;
  }
  return (s - 1.0) * 1e6;
}

void ObjectRefineOptions::Check() const {
  CHECK_OPTION("ObjectRefineOptions", default_sigma_mm, default_sigma_mm > 0);
  for (const ScaleDistance& d : distances) {
    if (!(d.mm > 0 && d.sigma_mm > 0)) {
      throw OptionError("ObjectRefineOptions.distances: " + d.text +
                        ": distance and sigma must be positive");
    }
  }
}

double FileScaleSigmaPpm(const ObjectModel& object) {
  if (object.targets.size() < 2) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Target& t : object.targets) mean += t.xyz;
  mean /= static_cast<double>(object.targets.size());
  // The scale of a similarity fit: sum (x_i - m) . e_i / sum |x_i - m|^2,
  // whose variance is sum sigma_i^2 |x_i - m|^2 / (sum |x_i - m|^2)^2.
  double spread = 0, var = 0;
  for (const Target& t : object.targets) {
    const double r2 = (t.xyz - mean).squaredNorm();
    spread += r2;
    var += t.sigma_mm * t.sigma_mm * r2;
  }
  return spread > 0 ? 1e6 * std::sqrt(var) / spread : 0;
}

void RefineObjects(const ObjectRefineOptions& options,
                   const std::vector<ObjectModel>& objects,
                   const std::vector<int>& object_of_frame, const AdjustOptions& adjust,
                   NetworkProblem* problem, AdjustSummary* summary,
                   RefinedObjects* refined) {
  options.Check();
  THROW_CHECK_EQ(object_of_frame.size(), problem->frames.size());
  // Each observed target one point, matched to its object file's entry.
  std::map<Key, int> target_of;
  for (size_t o = 0; o < objects.size(); ++o) {
    for (size_t t = 0; t < objects[o].targets.size(); ++t) {
      const Eigen::Vector3d& x = objects[o].targets[t].xyz;
      target_of[{static_cast<int>(o), x.x(), x.y(), x.z()}] = static_cast<int>(t);
    }
  }
  std::map<std::pair<int, int>, int> point_of;  // (object, target) -> point
  std::vector<std::pair<int, int>> target_of_point;
  problem->points.clear();
  problem->distances.clear();
  for (NetworkProblem::Observation& obs : problem->observations) {
    const int object = object_of_frame[obs.frame];
    const Eigen::Vector3d& x = obs.xyz_object;
    const auto it = target_of.find({object, x.x(), x.y(), x.z()});
    if (it == target_of.end()) continue;  // not a file's target: stays fixed
    const auto [p, inserted] = point_of.emplace(
        std::make_pair(object, it->second), static_cast<int>(problem->points.size()));
    if (inserted) {
      const Target& target = objects[object].targets[it->second];
      NetworkProblem::Point point;
      point.xyz = point.nominal = target.xyz;
      point.sigma_mm = target.sigma_mm > 0 ? target.sigma_mm : options.default_sigma_mm;
      problem->points.push_back(point);
      target_of_point.push_back(p->first);
    }
    obs.point = p->second;
  }
  for (const ScaleDistance& d : options.distances) {
    const auto a = point_of.find({d.object, d.a});
    const auto b = point_of.find({d.object, d.b});
    if (a == point_of.end() || b == point_of.end()) {
      throw InputError("--scale-distance " + d.text +
                       ": a target of it was never seen; choose two targets the "
                       "cameras see");
    }
    problem->distances.push_back({a->second, b->second, d.mm, d.sigma_mm});
  }
  AdjustNetwork(adjust, problem, summary);
  // The refined files, and how far each object's targets moved from the file
  // beyond a similarity.
  refined->objects = objects;
  refined->per_object.assign(objects.size(), RefinedObjects::PerObject());
  for (size_t o = 0; o < objects.size(); ++o) {
    std::vector<int> points;
    for (size_t p = 0; p < target_of_point.size(); ++p) {
      if (target_of_point[p].first == static_cast<int>(o)) points.push_back(p);
    }
    RefinedObjects::PerObject& per = refined->per_object[o];
    per.targets = static_cast<int>(points.size());
    for (const int p : points) {
      refined->objects[o].targets[target_of_point[p].second].xyz =
          problem->points[p].xyz;
    }
    if (points.size() < 4) continue;
    Eigen::Matrix3Xd from(3, points.size()), to(3, points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      from.col(i) = problem->points[points[i]].nominal;
      to.col(i) = problem->points[points[i]].xyz;
    }
    const Eigen::Matrix4d S = Eigen::umeyama(from, to, true);
    const double scale = S.block<3, 3>(0, 0).col(0).norm();
    per.scale_ppm = (scale - 1.0) * 1e6;
    double sum = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d moved =
          S.block<3, 3>(0, 0) * from.col(i) + S.block<3, 1>(0, 3) - to.col(i);
      sum += moved.squaredNorm();
      per.moved_max_mm = std::max(per.moved_max_mm, moved.norm());
    }
    per.moved_rms_mm = std::sqrt(sum / points.size());
  }
}

}  // namespace retrotrack
