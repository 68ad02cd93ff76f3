#include "modules/sim/cell.h"

#include <cmath>
#include <random>
#include <string>

#include "modules/core/check.h"

namespace retrotrack {

void CellOptions::Check() const {
  CHECK_OPTION("CellOptions", num_cameras, num_cameras >= 1 && num_cameras <= 64);
  CHECK_OPTION("CellOptions", width, width >= 16);
  CHECK_OPTION("CellOptions", height, height >= 16);
}

Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();  // looking straight down
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_camera_world;
  R_camera_world.row(0) = x.transpose();
  R_camera_world.row(1) = y.transpose();
  R_camera_world.row(2) = z.transpose();
  return Rigid3d::FromRotationTranslation(R_camera_world, -R_camera_world * centre);
}

Network MakeCell(const CellOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed * 7919 + 17);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double f_px = options.focal_mm * 1000.0 / options.pixel_um;

  Network network;
  network.world = "robot base: x towards the working volume, z up (simulated cell)";
  for (int i = 0; i < options.num_cameras; ++i) {
    const double azimuth = M_PI / 4 + 2 * M_PI * i / options.num_cameras;
    // Nodes are not placed exactly: a few centimetres off the ring, and not
    // aimed exactly at the centre.
    const Eigen::Vector3d centre =
        options.volume_centre_mm +
        Eigen::Vector3d(
            options.ring_radius_mm * std::cos(azimuth) + 40 * uni(rng),
            options.ring_radius_mm * std::sin(azimuth) + 40 * uni(rng),
            options.camera_height_mm - options.volume_centre_mm.z() + 40 * uni(rng));
    const Eigen::Vector3d aim =
        options.volume_centre_mm +
        Eigen::Vector3d(60 * uni(rng), 60 * uni(rng), 40 * uni(rng));

    NetworkCamera node;
    Camera& cam = node.camera;
    cam.id = "node" + std::to_string(i + 1);
    cam.width = options.width;
    cam.height = options.height;
    cam.fx = f_px * (1 + 0.01 * uni(rng));
    cam.fy = cam.fx * (1 + 0.0005 * uni(rng));
    cam.cx = (options.width - 1) / 2.0 + 12 * uni(rng);
    cam.cy = (options.height - 1) / 2.0 + 12 * uni(rng);
    // A 12 mm lens on a 2/3" sensor: mild barrel distortion, 20 to 40 px at
    // the corners, and a little decentring.
    cam.distortion = {-0.09 + 0.03 * uni(rng), 0.10 + 0.05 * uni(rng), 2e-4 * uni(rng),
                      2e-4 * uni(rng), -0.02 + 0.02 * uni(rng)};
    node.T_camera_world = LookAt(centre, aim);
    network.cameras.push_back(node);
  }
  return network;
}

}  // namespace retrotrack
