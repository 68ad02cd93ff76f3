#include "modules/bundle/camera_graph.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "modules/core/check.h"

namespace retrotrack {

namespace {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The robust mean of relative poses (see the header); false below
// min_shared_frames inliers.
bool RobustMean(const std::vector<Rigid3d>& poses, const CameraGraphOptions& options,
                CameraGraph::Edge* edge) {
  const int n = static_cast<int>(poses.size());
  edge->shared = n;
  if (n < options.min_shared_frames) return false;
  // The medoid rotation.
  int medoid = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    double sum = 0;
    for (int j = 0; j < n; ++j)
      sum += RotationAngleDeg(poses[i].rotation, poses[j].rotation);
    if (sum < best) {
      best = sum;
      medoid = i;
    }
  }
  std::vector<int> inliers;
  for (int i = 0; i < n; ++i) {
    if (RotationAngleDeg(poses[i].rotation, poses[medoid].rotation) <=
        options.max_rotation_deg) {
      inliers.push_back(i);
    }
  }
  // The median translation of those, and the ones near it.
  Eigen::Vector3d median;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v;
    for (int i : inliers) v.push_back(poses[i].translation[k]);
    median[k] = Median(v);
  }
  std::vector<int> kept;
  for (int i : inliers) {
    if ((poses[i].translation - median).norm() <= options.max_translation_mm) {
      kept.push_back(i);
    }
  }
  edge->inliers = static_cast<int>(kept.size());
  if (edge->inliers < options.min_shared_frames) return false;
  // Their mean: quaternions aligned with the medoid's sign, summed and
  // normalised (the chordal mean for rotations this close).
  const Eigen::Quaterniond& q0 = poses[medoid].rotation;
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (int i : kept) {
    Eigen::Vector4d q = poses[i].rotation.coeffs();
    if (q.dot(q0.coeffs()) < 0) q = -q;
    sum += q;
    t += poses[i].translation;
  }
  Eigen::Quaterniond mean;
  mean.coeffs() = sum.normalized();
  t /= static_cast<double>(kept.size());
  edge->T_a_b = Rigid3d(mean, t);
  double r2 = 0, t2 = 0;
  for (int i : kept) {
    const double r = RotationAngleDeg(poses[i].rotation, mean);
    r2 += r * r;
    t2 += (poses[i].translation - t).squaredNorm();
  }
  edge->rotation_rms_deg = std::sqrt(r2 / kept.size());
  edge->translation_rms_mm = std::sqrt(t2 / kept.size());
  return true;
}

}  // namespace

void CameraGraphOptions::Check() const {
  CHECK_OPTION("CameraGraphOptions", min_shared_frames, min_shared_frames >= 1);
  CHECK_OPTION("CameraGraphOptions", max_rotation_deg, max_rotation_deg > 0);
  CHECK_OPTION("CameraGraphOptions", max_translation_mm, max_translation_mm > 0);
  CHECK_OPTION("CameraGraphOptions", reference, reference >= -1);
}

bool BuildCameraGraph(const std::vector<std::map<int, Rigid3d>>& sightings,
                      const CameraGraphOptions& options, CameraGraph* graph) {
  options.Check();
  const int n = static_cast<int>(sightings.size());
  *graph = CameraGraph();
  graph->placed.assign(n, false);
  graph->T_camera_reference.assign(n, Rigid3d());
  graph->parent.assign(n, -1);
  if (n == 0) {
    graph->error = "no cameras";
    return false;
  }
  THROW_CHECK_LT(options.reference, n);
  // Every pair's edge.
  std::vector<int> weight(n, 0);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      std::vector<Rigid3d> relative;
      for (const auto& [frame, T_a_object] : sightings[a]) {
        const auto it = sightings[b].find(frame);
        if (it != sightings[b].end())
          relative.push_back(T_a_object * it->second.Inverse());
      }
      CameraGraph::Edge edge;
      edge.a = a;
      edge.b = b;
      if (!RobustMean(relative, options, &edge)) continue;
      weight[a] += edge.inliers;
      weight[b] += edge.inliers;
      graph->edges.push_back(edge);
    }
  }
  graph->reference =
      options.reference >= 0
          ? options.reference
          : static_cast<int>(std::max_element(weight.begin(), weight.end()) -
                             weight.begin());
  // Prim's maximum spanning tree from the reference.
  graph->placed[graph->reference] = true;
  while (true) {
    const CameraGraph::Edge* best = nullptr;
    for (const CameraGraph::Edge& e : graph->edges) {
      if (graph->placed[e.a] == graph->placed[e.b]) continue;
      if (best == nullptr || e.inliers > best->inliers) best = &e;
    }
    if (best == nullptr) break;
    // T_child_reference = T_child_parent * T_parent_reference.
    const bool a_placed = graph->placed[best->a];
    const int parent = a_placed ? best->a : best->b;
    const int child = a_placed ? best->b : best->a;
    const Rigid3d T_child_parent = a_placed ? best->T_a_b.Inverse() : best->T_a_b;
    graph->T_camera_reference[child] =
        T_child_parent * graph->T_camera_reference[parent];
    graph->parent[child] = parent;
    graph->placed[child] = true;
  }
  std::string missing;
  for (int c = 0; c < n; ++c) {
    if (!graph->placed[c]) missing += (missing.empty() ? "" : ", ") + std::to_string(c);
  }
  if (!missing.empty()) {
    graph->error = "camera(s) " + missing + " share no agreeing frames with the others";
    return false;
  }
  return true;
}

}  // namespace retrotrack
