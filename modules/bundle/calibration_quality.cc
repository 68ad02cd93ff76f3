#include "modules/bundle/calibration_quality.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "modules/core/check.h"

namespace retrotrack {

namespace {

std::string Fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

// Least-squares intersection of rays (origins, unit directions).
Eigen::Vector3d Intersect(const std::vector<Eigen::Vector3d>& origins,
                          const std::vector<Eigen::Vector3d>& directions) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < origins.size(); ++i) {
    const Eigen::Matrix3d P =
        Eigen::Matrix3d::Identity() - directions[i] * directions[i].transpose();
    A += P;
    b += P * origins[i];
  }
  return A.partialPivLu().solve(b);
}

void AssessObjects(const NetworkProblem& problem,
                   const std::vector<int>& object_of_frame, CalibrationQuality* q) {
  // (frame, target coordinates) -> the rays of its observations.
  using Key = std::tuple<int, double, double, double>;
  std::map<Key, std::pair<std::vector<Eigen::Vector3d>, std::vector<Eigen::Vector3d>>>
      rays;
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.rejected) continue;
    const NetworkProblem::CameraState& c = problem.cameras[o.camera];
    const Rigid3d T_world_camera = c.T_camera_world.Inverse();
    auto& r = rays[{o.frame, o.xyz_object.x(), o.xyz_object.y(), o.xyz_object.z()}];
    r.first.push_back(T_world_camera.translation);
    r.second.push_back(T_world_camera.rotation * c.camera.PixelRay(o.uv_px));
  }
  std::vector<double> sum(q->objects.size(), 0.0);
  for (const auto& [key, r] : rays) {
    if (r.first.size() < 2) continue;
    const int frame = std::get<0>(key);
    const int object = object_of_frame[frame];
    const Eigen::Vector3d xyz(std::get<1>(key), std::get<2>(key), std::get<3>(key));
    const Eigen::Vector3d X =
        problem.frames[frame].T_world_object.Inverse() * Intersect(r.first, r.second);
    const double d = (X - xyz).norm();
    ObjectQuality& oq = q->objects[object];
    sum[object] += d * d;
    oq.max_mm = std::max(oq.max_mm, d);
    ++oq.points;
  }
  // Frames and tilt: each frame's rotation against the chordal mean.
  std::vector<Eigen::Matrix3d> mean(q->objects.size(), Eigen::Matrix3d::Zero());
  for (size_t f = 0; f < problem.frames.size(); ++f) {
    mean[object_of_frame[f]] += problem.frames[f].T_world_object.RotationMatrix();
    ++q->objects[object_of_frame[f]].frames;
  }
  for (size_t o = 0; o < q->objects.size(); ++o) {
    ObjectQuality& oq = q->objects[o];
    if (oq.points > 0) oq.rms_mm = std::sqrt(sum[o] / oq.points);
    if (oq.frames == 0) continue;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(mean[o],
                                          Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
    if (R.determinant() < 0) {
      Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
      D(2, 2) = -1;
      R = svd.matrixU() * D * svd.matrixV().transpose();
    }
    const Eigen::Quaterniond qm(R);
    for (size_t f = 0; f < problem.frames.size(); ++f) {
      if (object_of_frame[f] != static_cast<int>(o)) continue;
      oq.tilt_deg = std::max(
          oq.tilt_deg, RotationAngleDeg(problem.frames[f].T_world_object.rotation, qm));
    }
  }
}

void Warn(const QualityOptions& options, CalibrationQuality* q) {
  int frames = 0;
  for (const ObjectQuality& o : q->objects) frames += o.frames;
  if (frames < options.min_frames) {
    q->warnings.push_back(std::to_string(frames) + " frames adjusted (fewer than " +
                          std::to_string(options.min_frames) +
                          "): the intrinsics rest on few poses; capture the object "
                          "in more places through the volume");
  }
  for (const CameraQuality& c : q->cameras) {
    if (c.frames < options.min_camera_frames) {
      q->warnings.push_back("camera " + c.id + " saw the object in " +
                            std::to_string(c.frames) + " frames (fewer than " +
                            std::to_string(options.min_camera_frames) +
                            "): move the object where it sees it");
    }
    if (c.coverage.fraction < options.min_coverage) {
      q->warnings.push_back(
          "camera " + c.id + ": the observations cover " +
          Fixed(100 * c.coverage.fraction, 0) + "% of its image (" +
          std::to_string(c.coverage.covered) + " of " +
          std::to_string(c.coverage.cells) +
          " cells): its distortion is extrapolated beyond them; show it the object "
          "near its image's edges and corners");
    }
    if (c.linked.size() == 1) {
      q->warnings.push_back("camera " + c.id + " shares frames only with camera " +
                            c.linked.front() +
                            ": its place rests on that one link; move the object "
                            "where a third camera sees it too");
    }
  }
  for (const ObjectQuality& o : q->objects) {
    if (o.frames > 0 && o.tilt_deg < options.min_tilt_deg) {
      q->warnings.push_back("object " + o.name + " was turned at most " +
                            Fixed(o.tilt_deg, 1) +
                            " degrees from its mean orientation: focal lengths and "
                            "radial distortion are then hard to tell apart; tilt it "
                            "20 to 50 degrees in some frames");
    }
  }
}

}  // namespace

CalibrationQuality AssessCalibration(const NetworkProblem& problem,
                                     const std::vector<int>& object_of_frame,
                                     const std::vector<std::string>& camera_ids,
                                     const std::vector<std::string>& object_names,
                                     const QualityOptions& options) {
  THROW_CHECK_EQ(object_of_frame.size(), problem.frames.size());
  THROW_CHECK_EQ(camera_ids.size(), problem.cameras.size());
  const int n = static_cast<int>(problem.cameras.size());
  CalibrationQuality q;
  q.cameras.resize(n);
  q.objects.resize(object_names.size());
  for (size_t o = 0; o < object_names.size(); ++o) q.objects[o].name = object_names[o];
  std::vector<std::set<int>> frames_of(n);
  std::vector<double> sum(n, 0.0);
  const std::vector<Eigen::Vector2d> r = Residuals(problem);
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const NetworkProblem::Observation& o = problem.observations[i];
    CameraQuality& c = q.cameras[o.camera];
    if (o.rejected) {
      ++c.rejected;
      continue;
    }
    ++c.observations;
    sum[o.camera] += r[i].squaredNorm();
    frames_of[o.camera].insert(o.frame);
  }
  for (int c = 0; c < n; ++c) {
    CameraQuality& cq = q.cameras[c];
    cq.id = camera_ids[c];
    cq.frames = static_cast<int>(frames_of[c].size());
    if (cq.observations > 0) cq.rms_px = std::sqrt(sum[c] / cq.observations);
    cq.coverage = MeasureCoverage(problem, c);
    for (int d = 0; d < n; ++d) {
      if (d == c) continue;
      int shared = 0;
      for (const int f : frames_of[c]) shared += frames_of[d].count(f) > 0;
      if (shared >= options.min_shared_frames) cq.linked.push_back(camera_ids[d]);
    }
  }
  AssessObjects(problem, object_of_frame, &q);
  Warn(options, &q);
  return q;
}

nlohmann::json CameraQualityJson(const CameraQuality& q) {
  return {{"frames", q.frames},
          {"rejected", q.rejected},
          {"coverage", q.coverage.fraction},
          {"coverage_cells", {q.coverage.covered, q.coverage.cells}},
          {"linked", q.linked}};
}

nlohmann::json ObjectQualityJson(const ObjectQuality& q) {
  return {{"name", q.name},
          {"frames", q.frames},
          {"points", q.points},
          {"residual_rms_mm", q.rms_mm},
          {"residual_max_mm", q.max_mm},
          {"tilt_deg", q.tilt_deg}};
}

}  // namespace retrotrack
