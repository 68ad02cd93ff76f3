#include "modules/sim/target_field.h"

#include <cmath>

#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

namespace retrotrack {

ObjectModel MakeTargetField(const Camera& camera, const TargetFieldOptions& options) {
  std::mt19937_64 rng(options.seed * 2654435761ull + 11);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  ObjectModel field;
  field.name = "field";
  struct Placed {
    Eigen::Vector2d uv;
    double diameter_px;
  };
  std::vector<Placed> placed;
  const double f = 0.5 * (camera.fx + camera.fy);
  int attempts = 0;
  while (static_cast<int>(field.targets.size()) < options.targets &&
         attempts++ < 100000) {
    const double d_px = options.min_diameter_px +
                        (options.max_diameter_px - options.min_diameter_px) * uni(rng);
    const double z = options.min_distance_mm +
                     (options.max_distance_mm - options.min_distance_mm) * uni(rng);
    Eigen::Vector2d uv;
    const bool neighbour = !placed.empty() && uni(rng) < options.neighbour_fraction;
    if (neighbour) {
      const Placed& other = placed[static_cast<size_t>(uni(rng) * placed.size())];
      const double gap = (1.3 + 1.2 * uni(rng)) * 0.5 * (d_px + other.diameter_px);
      const double a = 2 * M_PI * uni(rng);
      uv = other.uv + gap * Eigen::Vector2d(std::cos(a), std::sin(a));
    } else {
      uv = Eigen::Vector2d(
          options.border_px + (camera.width - 2 * options.border_px) * uni(rng),
          options.border_px + (camera.height - 2 * options.border_px) * uni(rng));
    }
    if (uv.x() < options.border_px || uv.y() < options.border_px ||
        uv.x() > camera.width - options.border_px ||
        uv.y() > camera.height - options.border_px) {
      continue;
    }
    bool ok = true;
    for (const Placed& p : placed) {
      const double dist = (p.uv - uv).norm();
      const double limit = (neighbour ? 1.25 : 4.0) * 0.5 * (d_px + p.diameter_px);
      if (dist < limit) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    const Eigen::Vector2d xy = camera.ImageToNormalized(uv);
    Target t;
    t.name = "F" + std::to_string(field.targets.size() + 1);
    t.xyz = Eigen::Vector3d(xy.x() * z, xy.y() * z, z);
    t.diameter_mm = d_px * z / f;
    // Facing the camera, tilted by up to max_tilt about a random axis.
    const Eigen::Vector3d to_camera = -t.xyz.normalized();
    const double tilt = options.max_tilt_deg * M_PI / 180 * std::sqrt(uni(rng));
    Eigen::Vector3d axis =
        to_camera.cross(Eigen::Vector3d(uni(rng) - 0.5, uni(rng) - 0.5, 0));
    if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitX();
    t.normal = Eigen::AngleAxisd(tilt, axis.normalized()) * to_camera;
    field.targets.push_back(t);
    placed.push_back({uv, d_px});
  }
  return field;
}

}  // namespace retrotrack
