// Test scenes for target naming: the simulated cell's cameras looking at the
// cube and the artefact at random poses in the working volume, and blob lists
// made from the true image points (noise, dropped dots, merged dots at
// grazing views, distractor blobs), without rendering images. Shared by the
// codes tests and bench/codes_bench.cc.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "modules/core/camera.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"
#include "modules/detect/blob.h"
#include "modules/sim/cell.h"

namespace retrotrack {
namespace testing_codes {

struct TruthPoint {
  std::string name;  // "object/target"
  Eigen::Vector2d uv;
  double diameter_px = 0;
  double minor_px = 0;
  double view_angle_deg = 0;
};

// The visibility rules of the renderer (modules/sim/render.cc): in front,
// discs seen at less than max_view_deg, not behind a body box (discs not by
// their own), inside the image.
inline std::vector<TruthPoint> ProjectScene(
    const Camera& camera, const Rigid3d& T_camera_world,
    const std::vector<const ObjectModel*>& objects,
    const std::vector<Rigid3d>& T_world_object, double max_view_deg = 85.0,
    std::vector<TruthPoint>* all = nullptr) {
  std::vector<TruthPoint> points;
  const Eigen::Vector3d centre_world = T_camera_world.Inverse().translation;
  const double f = 0.5 * (camera.fx + camera.fy);
  for (size_t o = 0; o < objects.size(); ++o) {
    const Rigid3d T_camera_object = T_camera_world * T_world_object[o];
    for (const Target& target : objects[o]->targets) {
      const Eigen::Vector3d X = T_camera_object * target.xyz;
      if (X.z() <= 1.0) continue;
      if (all != nullptr) {
        TruthPoint a;
        a.name = objects[o]->name + "/" + target.name;
        camera.Project(X, &a.uv);
        all->push_back(a);
      }
      double view = 0, cos_view = 1;
      if (target.shape == TargetShape::kDisc) {
        cos_view = -(T_camera_object.rotation * target.normal).dot(X) / X.norm();
        view = std::acos(std::clamp(cos_view, -1.0, 1.0)) * 180.0 / M_PI;
        if (view >= max_view_deg) continue;
      }
      bool hidden = false;
      const Eigen::Vector3d X_world = T_world_object[o] * target.xyz;
      for (size_t p = 0; p < objects.size() && !hidden; ++p) {
        if (!objects[p]->body) continue;
        if (p == o && target.shape == TargetShape::kDisc) continue;
        const Rigid3d T_p_world = T_world_object[p].Inverse();
        hidden = objects[p]->body->Blocks(T_p_world * centre_world, T_p_world * X_world,
                                          0.3);
      }
      if (hidden) continue;
      Eigen::Vector2d uv;
      if (!camera.Project(X, &uv) || !camera.IsInImage(uv, 3.0)) continue;
      TruthPoint t;
      t.name = objects[o]->name + "/" + target.name;
      t.uv = uv;
      t.diameter_px = f * target.diameter_mm / X.z();
      t.minor_px = t.diameter_px * std::max(cos_view, 0.05);
      t.view_angle_deg = view;
      points.push_back(t);
    }
  }
  return points;
}

struct BlobNoise {
  double min_sigma_px = 0.02;
  double max_sigma_px = 0.1;
  double drop_probability = 0.03;
  double distractors_mean = 8;       // uniform over the image
  double near_distractors_mean = 2;  // within 60 px of a target
  double psf_px = 1.6;               // added in quadrature to sizes
};

// Blobs of the truth points; truth_of_blob[i] is the truth point of blob i or
// -1 (distractor or merged pair).
inline std::vector<Blob> MakeBlobs(const std::vector<TruthPoint>& truth,
                                   const Camera& camera, const BlobNoise& noise,
                                   std::mt19937_64& rng,
                                   std::vector<int>* truth_of_blob) {
  std::uniform_real_distribution<double> uni(0, 1);
  std::normal_distribution<double> gauss(0, 1);
  std::vector<Blob> blobs;
  truth_of_blob->clear();
  std::vector<char> taken(truth.size(), 0);
  auto size = [&](double d) { return std::sqrt(d * d + noise.psf_px * noise.psf_px); };
  for (size_t i = 0; i < truth.size(); ++i) {
    if (taken[i]) continue;
    // Dots whose images overlap merge: the detector reports one blob between
    // them (the worst case for naming) or rejects it.
    int merged = -1;
    for (size_t j = i + 1; j < truth.size(); ++j) {
      if (taken[j]) continue;
      const double gap = (truth[i].uv - truth[j].uv).norm();
      if (gap < 0.5 * (truth[i].minor_px + truth[j].minor_px) + 1.0)
        merged = static_cast<int>(j);
    }
    if (merged >= 0) {
      taken[i] = taken[merged] = 1;
      if (uni(rng) < 0.5) {
        Blob b;
        const Eigen::Vector2d m = 0.5 * (truth[i].uv + truth[merged].uv);
        b.u = m.x();
        b.v = m.y();
        b.diameter_px = size(truth[i].diameter_px) * 1.3;
        b.major_px = b.diameter_px * 1.2;
        b.minor_px = b.diameter_px * 0.7;
        b.quality = 0.5;
        blobs.push_back(b);
        truth_of_blob->push_back(-1);
      }
      continue;
    }
    taken[i] = 1;
    if (uni(rng) < noise.drop_probability) continue;
    const double sigma =
        noise.min_sigma_px + (noise.max_sigma_px - noise.min_sigma_px) * uni(rng);
    Blob b;
    b.u = truth[i].uv.x() + sigma * gauss(rng);
    b.v = truth[i].uv.y() + sigma * gauss(rng);
    b.sigma_px = sigma;
    b.major_px = size(truth[i].diameter_px);
    b.minor_px = size(truth[i].minor_px);
    b.diameter_px = std::sqrt(b.major_px * b.minor_px);
    b.quality = 0.9;
    blobs.push_back(b);
    truth_of_blob->push_back(static_cast<int>(i));
  }
  auto distractor = [&](double u, double v) {
    if (!camera.IsInImage(Eigen::Vector2d(u, v), 2.0)) return;
    Blob b;
    b.u = u;
    b.v = v;
    b.diameter_px = 2.5 + 12 * uni(rng);
    b.major_px = b.diameter_px * (1 + 0.3 * uni(rng));
    b.minor_px = b.diameter_px * b.diameter_px / b.major_px;
    b.quality = 0.5 + 0.5 * uni(rng);
    blobs.push_back(b);
    truth_of_blob->push_back(-1);
  };
  std::poisson_distribution<int> far(noise.distractors_mean),
      near(noise.near_distractors_mean);
  for (int k = far(rng); k > 0; --k)
    distractor(camera.width * uni(rng), camera.height * uni(rng));
  if (!truth.empty()) {
    for (int k = near(rng); k > 0; --k) {
      const TruthPoint& t =
          truth[static_cast<size_t>(uni(rng) * truth.size()) % truth.size()];
      distractor(t.uv.x() + 120 * (uni(rng) - 0.5), t.uv.y() + 120 * (uni(rng) - 0.5));
    }
  }
  // Detection order is scan order, not truth order.
  std::vector<size_t> order(blobs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<Blob> shuffled;
  std::vector<int> truth_shuffled;
  for (size_t i : order) {
    shuffled.push_back(blobs[i]);
    truth_shuffled.push_back((*truth_of_blob)[i]);
  }
  *truth_of_blob = truth_shuffled;
  return shuffled;
}

// A random rotation (uniform on SO(3)).
inline Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0, 1);
  Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
  return q.normalized();
}

// Random poses of the objects in the working volume, at least `min_gap_mm`
// between their origins.
inline std::vector<Rigid3d> RandomPoses(size_t count, std::mt19937_64& rng,
                                        double min_gap_mm = 260.0) {
  std::uniform_real_distribution<double> uni(-1, 1);
  const Eigen::Vector3d centre(900, 0, 600), half(550, 550, 350);
  std::vector<Rigid3d> poses;
  while (poses.size() < count) {
    const Eigen::Vector3d t =
        centre +
        Eigen::Vector3d(half.x() * uni(rng), half.y() * uni(rng), half.z() * uni(rng));
    bool clear = true;
    for (const Rigid3d& p : poses)
      clear = clear && (p.translation - t).norm() >= min_gap_mm;
    if (clear) poses.emplace_back(RandomRotation(rng), t);
  }
  return poses;
}

// Naming outcome against the truth, with the rate per viewing angle bin
// (10 degrees; spheres count as 0).
struct Tally {
  long long truth_points = 0;  // visible per the truth (before drops and merges)
  long long visible = 0;       // truth points that became a blob of their own
  long long named = 0;         // named correctly
  long long wrong = 0;  // named, but not their truth name (or a distractor named)
  long long by_angle_visible[9] = {};
  long long by_angle_named[9] = {};
  // Distractor blobs named as a target whose own image is missing (hidden,
  // dropped) and that sit within `coincident_px` of that target's true
  // projection, at its size: indistinguishable from it by geometry.
  long long coincident = 0;
  double coincident_px = 1.5;
  std::vector<std::string> wrong_examples;

  void Add(const std::vector<TruthPoint>& truth, const std::vector<int>& truth_of_blob,
           const std::vector<std::string>& names,
           const std::vector<Blob>* blobs = nullptr,
           const std::vector<TruthPoint>* all = nullptr) {
    truth_points += static_cast<long long>(truth.size());
    for (size_t b = 0; b < names.size(); ++b) {
      const int t = truth_of_blob[b];
      if (t >= 0) {
        ++visible;
        const int bin = std::min(8, static_cast<int>(truth[t].view_angle_deg / 10));
        ++by_angle_visible[bin];
        if (names[b] == truth[t].name) {
          ++named;
          ++by_angle_named[bin];
        }
      }
      if (!names[b].empty() && (t < 0 || names[b] != truth[t].name)) {
        if (t < 0 && blobs != nullptr && all != nullptr) {
          bool own_blob = false;
          for (size_t o = 0; o < names.size(); ++o) {
            own_blob = own_blob || (truth_of_blob[o] >= 0 &&
                                    truth[truth_of_blob[o]].name == names[b]);
          }
          bool near = false;
          for (const TruthPoint& a : *all) {
            near = near ||
                   (a.name == names[b] &&
                    (a.uv - Eigen::Vector2d((*blobs)[b].u, (*blobs)[b].v)).norm() <=
                        coincident_px);
          }
          if (!own_blob && near) {
            ++coincident;
            continue;
          }
        }
        ++wrong;
        if (wrong_examples.size() < 10) {
          std::string where;
          if (blobs != nullptr && all != nullptr) {
            for (const TruthPoint& a : *all) {
              if (a.name != names[b]) continue;
              char text[96];
              std::snprintf(
                  text, sizeof(text), " %.2f px from its true image (%.1f px across)",
                  (a.uv - Eigen::Vector2d((*blobs)[b].u, (*blobs)[b].v)).norm(),
                  (*blobs)[b].diameter_px);
              where = text;
            }
          }
          wrong_examples.push_back(names[b] + " for " +
                                   (t < 0 ? "a distractor" : truth[t].name) + where);
        }
      }
    }
  }
  double Rate() const {
    return visible > 0 ? static_cast<double>(named) / visible : 0.0;
  }
};

}  // namespace testing_codes
}  // namespace retrotrack
