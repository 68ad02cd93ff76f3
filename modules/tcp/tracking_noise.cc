#include "modules/tcp/tracking_noise.h"

#include <cmath>
#include <random>

#include "modules/core/check.h"

namespace retrotrack {

void TrackingNoiseOptions::Check() const {
  CHECK_OPTION("TrackingNoiseOptions", sigma_mm, sigma_mm >= 0.0);
  CHECK_OPTION("TrackingNoiseOptions", sigma_deg, sigma_deg >= 0.0);
  CHECK_OPTION("TrackingNoiseOptions", outlier_mm, outlier_mm >= 0.0);
  CHECK_OPTION("TrackingNoiseOptions", outlier_fraction,
               outlier_fraction >= 0.0 && outlier_fraction <= 1.0);
}

void AddTrackingNoise(std::vector<PoseRecord>* records,
                      const TrackingNoiseOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed * 6364136223846793005ULL + 1442695040888963407ULL);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double sigma_rad = options.sigma_deg * M_PI / 180.0;
  for (PoseRecord& r : *records) {
    if (!r.ok()) continue;
    const Eigen::Vector3d w(gauss(rng), gauss(rng), gauss(rng));
    const Eigen::Vector3d rotation_vector = sigma_rad * w;
    const double angle = rotation_vector.norm();
    const Eigen::Quaterniond dq =
        angle > 0
            ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation_vector / angle))
            : Eigen::Quaterniond::Identity();
    Eigen::Vector3d dt(gauss(rng), gauss(rng), gauss(rng));
    dt *= options.sigma_mm;
    const bool candidate =
        options.outlier_object.empty() || r.object == options.outlier_object;
    // Draw always, so that the noise of a row does not depend on the others.
    const double u = uni(rng);
    Eigen::Vector3d direction(gauss(rng), gauss(rng), gauss(rng));
    if (candidate && u < options.outlier_fraction) {
      dt += options.outlier_mm * direction.normalized();
    }
    r.T_world_object =
        Rigid3d(r.T_world_object.rotation * dq, r.T_world_object.translation + dt);
  }
}

}  // namespace retrotrack
