#include "modules/detect/deblend.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "modules/detect/edge_model.h"

namespace retrotrack {

namespace {

// Geometry of one image at the current parameters, for one pixel.
struct EdgeTerm {
  double s = 0;           // signed distance to the rim, px (inside > 0)
  double nx = 0, ny = 0;  // outward normal of the rim
  double ds_dscale = 0;   // d s / d c
};

struct Shape {
  Eigen::Vector2d major_dir, minor_dir;
  double a = 1, b = 1;                   // semi-axes at scale 1
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // pixels it reaches (for speed)
};

EdgeTerm Edge(const Shape& shape, double scale, double u, double v, int x, int y) {
  const double dx = x - u, dy = y - v;
  const double p = shape.major_dir.x() * dx + shape.major_dir.y() * dy;
  const double q = shape.minor_dir.x() * dx + shape.minor_dir.y() * dy;
  const double ia2 = 1.0 / (scale * scale * shape.a * shape.a);
  const double ib2 = 1.0 / (scale * scale * shape.b * shape.b);
  const double rho2 = p * p * ia2 + q * q * ib2;
  const double gp = 2 * p * ia2, gq = 2 * q * ib2;
  const double gn = std::sqrt(gp * gp + gq * gq) + 1e-12;
  EdgeTerm e;
  e.s = (1 - rho2) / gn;
  e.nx = (gp * shape.major_dir.x() + gq * shape.minor_dir.x()) / gn;
  e.ny = (gp * shape.major_dir.y() + gq * shape.minor_dir.y()) / gn;
  e.ds_dscale = 2 * rho2 / (scale * gn);
  return e;
}

template <typename Pixel>
DeblendResult Fit(const Pixel* pixels, int width, int height, int max_value,
                  const std::vector<BlendImage>& images, double background,
                  double noise, const DeblendOptions& options) {
  DeblendResult result;
  const int K = static_cast<int>(images.size());
  if (K == 0) return result;
  const EdgeTables& edges = Edges();

  // Shapes and the window.
  std::vector<Shape> shapes(K);
  double wx0 = 1e18, wy0 = 1e18, wx1 = -1e18, wy1 = -1e18;
  const double reach = options.margin_px + 3 * options.initial_blur_px;
  for (int k = 0; k < K; ++k) {
    const BlendImage& im = images[k];
    Shape& s = shapes[k];
    s.minor_dir = im.minor_dir.norm() > 1e-9
                      ? Eigen::Vector2d(im.minor_dir.normalized())
                      : Eigen::Vector2d(0, 1);
    s.major_dir = Eigen::Vector2d(-s.minor_dir.y(), s.minor_dir.x());
    s.a = std::max(0.5, 0.5 * im.major_px);
    s.b = std::max(0.5, 0.5 * im.minor_px);
    const double r = s.a + reach;
    s.x0 = static_cast<int>(std::floor(im.uv.x() - r));
    s.x1 = static_cast<int>(std::ceil(im.uv.x() + r));
    s.y0 = static_cast<int>(std::floor(im.uv.y() - r));
    s.y1 = static_cast<int>(std::ceil(im.uv.y() + r));
    wx0 = std::min(wx0, im.uv.x() - r);
    wx1 = std::max(wx1, im.uv.x() + r);
    wy0 = std::min(wy0, im.uv.y() - r);
    wy1 = std::max(wy1, im.uv.y() + r);
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(wx0)));
  const int y0 = std::max(0, static_cast<int>(std::floor(wy0)));
  const int x1 = std::min(width - 1, static_cast<int>(std::ceil(wx1)));
  const int y1 = std::min(height - 1, static_cast<int>(std::ceil(wy1)));
  if (x1 < x0 || y1 < y0) return result;
  if ((x1 - x0 + 1) * (y1 - y0 + 1) > options.max_pixels) return result;

  // Parameters: u_k, v_k, A_k, then B, sigma_e, c.
  const int P = 3 * K + 3;
  const int iB = 3 * K, iS = 3 * K + 1, iC = 3 * K + 2;
  Eigen::VectorXd theta(P);
  for (int k = 0; k < K; ++k) {
    theta(3 * k) = images[k].uv.x();
    theta(3 * k + 1) = images[k].uv.y();
    theta(3 * k + 2) = 0;
  }
  theta(iB) = background;
  theta(iS) = options.initial_blur_px;
  theta(iC) = 1.0;

  auto for_pixels = [&](auto&& f) {
    for (int y = y0; y <= y1; ++y) {
      const Pixel* row = pixels + static_cast<size_t>(y) * width;
      for (int x = x0; x <= x1; ++x) {
        if (row[x] >= max_value) continue;
        f(x, y, static_cast<double>(row[x]));
      }
    }
  };

  // Amplitudes and background first: linear at the starting geometry.
  {
    Eigen::MatrixXd AtA = Eigen::MatrixXd::Zero(K + 1, K + 1);
    Eigen::VectorXd Atb = Eigen::VectorXd::Zero(K + 1);
    Eigen::VectorXd row(K + 1);
    for_pixels([&](int x, int y, double obs) {
      for (int k = 0; k < K; ++k) {
        double c = 0, d = 0;
        if (x >= shapes[k].x0 && x <= shapes[k].x1 && y >= shapes[k].y0 &&
            y <= shapes[k].y1) {
          const EdgeTerm e = Edge(shapes[k], 1.0, theta(3 * k), theta(3 * k + 1), x, y);
          edges.Eval(e.s / theta(iS), &c, &d);
        }
        row(k) = c;
      }
      row(K) = 1;
      AtA += row * row.transpose();
      Atb += row * obs;
    });
    const Eigen::VectorXd sol = AtA.ldlt().solve(Atb);
    if (!sol.allFinite()) return result;
    for (int k = 0; k < K; ++k) theta(3 * k + 2) = sol(k);
    theta(iB) = sol(K);
  }

  Eigen::MatrixXd JtJ(P, P);
  Eigen::VectorXd Jtr(P), J(P);
  auto evaluate = [&](const Eigen::VectorXd& th, bool jacobian, int* n_pixels) {
    double chi2 = 0;
    int n = 0;
    if (jacobian) {
      JtJ.setZero();
      Jtr.setZero();
    }
    for_pixels([&](int x, int y, double obs) {
      double model = th(iB);
      if (jacobian) {
        J.setZero();
        J(iB) = 1;
      }
      for (int k = 0; k < K; ++k) {
        const Shape& s = shapes[k];
        if (x < s.x0 || x > s.x1 || y < s.y0 || y > s.y1) continue;
        const EdgeTerm e = Edge(s, th(iC), th(3 * k), th(3 * k + 1), x, y);
        double c = 0, d = 0;
        edges.Eval(e.s / th(iS), &c, &d);
        const double A = th(3 * k + 2);
        model += A * c;
        if (jacobian && (c != 0 || d != 0)) {
          const double slope = A * d / th(iS);
          J(3 * k) = slope * e.nx;
          J(3 * k + 1) = slope * e.ny;
          J(3 * k + 2) = c;
          J(iS) += -slope * e.s / th(iS);
          J(iC) += slope * e.ds_dscale;
        }
      }
      const double r = obs - model;
      chi2 += r * r;
      ++n;
      if (jacobian) {
        JtJ.selfadjointView<Eigen::Lower>().rankUpdate(J);
        Jtr += J * r;
      }
    });
    *n_pixels = n;
    return chi2;
  };

  double lambda = 1e-3;
  int n = 0;
  double chi2 = evaluate(theta, true, &n);
  if (n <= P) return result;
  int iter = 0;
  for (; iter < options.max_iterations; ++iter) {
    Eigen::MatrixXd H = JtJ.selfadjointView<Eigen::Lower>();
    const Eigen::MatrixXd H0 = H;
    const Eigen::VectorXd g = Jtr;
    bool improved = false;
    Eigen::VectorXd delta;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      H = H0;
      for (int i = 0; i < P; ++i) H(i, i) += lambda * std::max(H0(i, i), 1e-9);
      delta = H.ldlt().solve(g);
      if (!delta.allFinite()) return result;
      Eigen::VectorXd trial = theta + delta;
      trial(iS) = std::clamp(trial(iS), 0.2, 4.0);
      trial(iC) = std::clamp(trial(iC), 0.5, 2.0);
      int m = 0;
      const double c2 = evaluate(trial, false, &m);
      if (c2 < chi2) {
        theta = trial;
        lambda = std::max(1e-7, lambda * 0.2);
        improved = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
    const double previous = chi2;
    chi2 = evaluate(theta, true, &n);
    double moved = 0;
    for (int k = 0; k < K; ++k) moved = std::max(moved, delta.segment<2>(3 * k).norm());
    if (moved < 1e-4 && previous - chi2 < 1e-6 * previous) break;
  }

  result.iterations = iter;
  result.pixels = n;
  result.rms = std::sqrt(chi2 / n);
  result.noise = noise;
  // Covariance: (J^T J)^-1 times the residual variance (or the noise
  // model's, whichever is larger: residuals of a wrong model are not noise).
  const Eigen::MatrixXd H = JtJ.selfadjointView<Eigen::Lower>();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(H);
  if (!lu.isInvertible()) return result;
  const Eigen::MatrixXd cov = lu.inverse();
  const double s2 = std::max(chi2 / std::max(1, n - P), noise * noise);
  result.uv.resize(K);
  result.sigma_px.resize(K);
  result.amplitude.resize(K);
  for (int k = 0; k < K; ++k) {
    result.uv[k] = Eigen::Vector2d(theta(3 * k), theta(3 * k + 1));
    const Eigen::Matrix2d c = s2 * cov.block<2, 2>(3 * k, 3 * k);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
    result.sigma_px[k] = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
    result.amplitude[k] = theta(3 * k + 2);
  }
  result.peak.assign(K, 0.0);
  for_pixels([&](int x, int y, double) {
    for (int k = 0; k < K; ++k) {
      const Shape& s = shapes[k];
      if (x < s.x0 || x > s.x1 || y < s.y0 || y > s.y1) continue;
      const EdgeTerm e = Edge(s, theta(iC), theta(3 * k), theta(3 * k + 1), x, y);
      double c = 0, d = 0;
      edges.Eval(e.s / theta(iS), &c, &d);
      result.peak[k] = std::max(result.peak[k], theta(3 * k + 2) * c);
    }
  });
  result.background = theta(iB);
  result.blur_px = theta(iS);
  result.scale = theta(iC);
  result.ok = theta.allFinite();
  return result;
}

}  // namespace

DeblendResult DeblendImages(const Image& image, const std::vector<BlendImage>& images,
                            double background, double noise,
                            const DeblendOptions& options) {
  if (image.empty()) return DeblendResult();
  if (image.bits == 16) {
    return Fit(image.data16.data(), image.width, image.height, image.MaxValue(), images,
               background, noise, options);
  }
  return Fit(image.data8.data(), image.width, image.height, image.MaxValue(), images,
             background, noise, options);
}

}  // namespace retrotrack
