#include "modules/codes/codebook.h"

#include <cmath>
#include <complex>
#include <map>

#include <Eigen/Dense>

#include "modules/codes/apriltag_tile.h"
#include "modules/codes/dot4.h"
#include "modules/core/errors.h"

namespace retrotrack {

namespace {

// A tile's dots must lie in a plane to this (mm) and match the family's
// layout to this (mm, after the best similarity fit).
constexpr double kPlaneToleranceMm = 0.5;
constexpr double kLayoutToleranceMm = 0.5;

// Best-fit plane of points: centroid and an orthonormal in-plane basis; the
// largest distance from the plane goes to *flatness.
void FitPlane(const std::vector<Eigen::Vector3d>& p, Eigen::Vector3d* centroid,
              Eigen::Matrix<double, 3, 2>* basis, double* flatness) {
  *centroid = Eigen::Vector3d::Zero();
  for (const auto& x : p) *centroid += x;
  *centroid /= static_cast<double>(p.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& x : p) cov += (x - *centroid) * (x - *centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d n = es.eigenvectors().col(0);
  basis->col(0) = es.eigenvectors().col(2);
  basis->col(1) = n.cross(basis->col(0));
  *flatness = 0;
  for (const auto& x : p)
    *flatness = std::max(*flatness, std::abs(n.dot(x - *centroid)));
}

// Largest residual (mm) of the best similarity (rotation, translation,
// scale when allow_scale) mapping `model` onto `points` (both 2D), keeping
// handedness.
double SimilarityResidual(const std::vector<Eigen::Vector2d>& model,
                          const std::vector<Eigen::Vector2d>& points,
                          bool allow_scale) {
  const size_t n = model.size();
  Eigen::Vector2d cm = Eigen::Vector2d::Zero(), cp = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    cm += model[i];
    cp += points[i];
  }
  cm /= n;
  cp /= n;
  // Complex-number least squares: p - cp = z * (m - cm).
  std::complex<double> num = 0;
  double den = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::complex<double> m(model[i].x() - cm.x(), model[i].y() - cm.y());
    const std::complex<double> p(points[i].x() - cp.x(), points[i].y() - cp.y());
    num += p * std::conj(m);
    den += std::norm(m);
  }
  std::complex<double> z = num / den;
  if (!allow_scale && std::abs(z) > 0) z /= std::abs(z);
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::complex<double> m(model[i].x() - cm.x(), model[i].y() - cm.y());
    const std::complex<double> p(points[i].x() - cp.x(), points[i].y() - cp.y());
    worst = std::max(worst, std::abs(p - z * m));
  }
  return worst;
}

}  // namespace

const char* CodeFamilyName(CodeFamily family) {
  switch (family) {
    case CodeFamily::kDot4:
      return "dot4";
    case CodeFamily::kApriltag36h11:
      return "apriltag36h11";
    case CodeFamily::kApriltag41h12:
      return "apriltag41h12";
  }
  return "?";
}

bool ParseCodeFamily(const std::string& name, CodeFamily* family) {
  for (CodeFamily f :
       {CodeFamily::kDot4, CodeFamily::kApriltag36h11, CodeFamily::kApriltag41h12}) {
    if (name == CodeFamilyName(f)) {
      *family = f;
      return true;
    }
  }
  return false;
}

int CodeFamilySize(CodeFamily family) {
  switch (family) {
    case CodeFamily::kDot4:
      return static_cast<int>(Dot4Dictionary().size());
    case CodeFamily::kApriltag36h11:
      return 587;
    case CodeFamily::kApriltag41h12:
      return 2115;
  }
  return 0;
}

int CodeBook::Find(CodeFamily family, int id) const {
  if (family == CodeFamily::kDot4) {
    return id >= 0 && id < static_cast<int>(dot4.size()) ? dot4[id] : -1;
  }
  for (size_t i = 0; i < tiles.size(); ++i) {
    if (tiles[i].family == family && tiles[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

CodeBook BuildCodeBook(const std::vector<ObjectModel>& objects,
                       const std::vector<std::string>& sources) {
  CodeBook book;
  book.dot4.assign(Dot4Dictionary().size(), -1);
  std::map<std::string, std::string> seen;  // "family:id" -> where
  for (size_t o = 0; o < objects.size(); ++o) {
    const ObjectModel& object = objects[o];
    const std::string source = o < sources.size() && !sources[o].empty()
                                   ? sources[o]
                                   : "object " + object.name;
    for (size_t t = 0; t < object.tiles.size(); ++t) {
      const Tile& tile = object.tiles[t];
      const std::string where =
          source + ": tiles[" + std::to_string(t) + "] (code \"" + tile.code + "\")";
      CodedTile coded;
      const int id = tile.Id();
      if (id < 0 || !ParseCodeFamily(tile.Family(), &coded.family)) {
        throw FormatError(where + ": unknown code family \"" + tile.Family() +
                          "\" (known: dot4, apriltag36h11, apriltag41h12)");
      }
      if (id >= CodeFamilySize(coded.family)) {
        throw FormatError(where + ": id " + std::to_string(id) +
                          " outside the family (0.." +
                          std::to_string(CodeFamilySize(coded.family) - 1) + ")");
      }
      coded.id = id;
      coded.object = static_cast<int>(o);
      coded.tile = static_cast<int>(t);
      const std::string key =
          std::string(CodeFamilyName(coded.family)) + ":" + std::to_string(id);
      const auto [it, inserted] = seen.emplace(key, where);
      if (!inserted) {
        throw FormatError(where + ": duplicate code " + key + " (also " + it->second +
                          ")");
      }
      if (tile.targets.size() != 4) {
        throw FormatError(where + ": a " + CodeFamilyName(coded.family) +
                          " tile has exactly 4 targets, not " +
                          std::to_string(tile.targets.size()));
      }
      std::vector<Eigen::Vector3d> xyz;
      double diameter = 0;
      for (const std::string& name : tile.targets) {
        const int index = object.FindTarget(name);
        if (index < 0)
          throw FormatError(where + ": names a missing target \"" + name + "\"");
        const Target& target = object.targets[index];
        if (target.shape != TargetShape::kDisc) {
          throw FormatError(where + ": target \"" + name +
                            "\" of a tile must be a disc");
        }
        coded.targets.push_back(index);
        xyz.push_back(target.xyz);
        diameter += target.diameter_mm / 4;
      }
      coded.dot_diameter_mm = diameter;
      Eigen::Vector3d centroid;
      Eigen::Matrix<double, 3, 2> basis;
      double flatness;
      FitPlane(xyz, &centroid, &basis, &flatness);
      if (flatness > kPlaneToleranceMm) {
        throw FormatError(where + ": the targets are not in a plane (" +
                          std::to_string(flatness) + " mm off)");
      }
      // In-plane coordinates with the plane's normal towards the targets'
      // facing side, so handedness is that of the printed tile.
      const Eigen::Vector3d normal = object.targets[coded.targets[0]].normal;
      Eigen::Vector3d e0 = basis.col(0);
      Eigen::Vector3d e1 = normal.cross(e0).normalized();
      std::vector<Eigen::Vector2d> plane;
      for (const auto& x : xyz)
        plane.emplace_back(e0.dot(x - centroid), e1.dot(x - centroid));
      std::vector<Eigen::Vector2d> layout;
      bool scale = false;
      if (coded.family == CodeFamily::kDot4) {
        for (const auto& d : Dot4Dictionary()[id].dots_mm) layout.push_back(d);
      } else {
        // Tag coordinates have y down as printed (apriltag_tile.h); the plane
        // coordinates here have y up.
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d t = AprilTileDotTag(coded.family, k);
          layout.emplace_back(t.x(), -t.y());
        }
        scale = true;  // the tag's printed size is the user's choice
      }
      const double residual = SimilarityResidual(layout, plane, scale);
      if (residual > kLayoutToleranceMm) {
        throw FormatError(where + ": the targets are not the " +
                          CodeFamilyName(coded.family) +
                          " layout of this code in the tile's order (off by " +
                          std::to_string(residual) + " mm)");
      }
      if (coded.family == CodeFamily::kDot4)
        book.dot4[id] = static_cast<int>(book.tiles.size());
      if (coded.family == CodeFamily::kApriltag36h11) book.has_apriltag36h11 = true;
      if (coded.family == CodeFamily::kApriltag41h12) book.has_apriltag41h12 = true;
      book.tiles.push_back(std::move(coded));
    }
  }
  return book;
}

}  // namespace retrotrack
