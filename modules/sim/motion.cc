#include "modules/sim/motion.h"

#include <cmath>
#include <random>
#include <string>

#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

namespace {

constexpr double kRadPerDeg = M_PI / 180.0;

// A rotation by a small random angle (1-sigma per axis, degrees).
Eigen::Quaterniond SmallRotation(std::mt19937_64& rng, double sigma_deg) {
  std::normal_distribution<double> gauss(0.0, sigma_deg * kRadPerDeg);
  const Eigen::Vector3d w(gauss(rng), gauss(rng), gauss(rng));
  const double angle = w.norm();
  if (angle < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

Eigen::Vector3d GaussVector(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> gauss(0.0, sigma);
  return Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
}

const Feature& RequireFeature(const ObjectModel& object, const std::string& name,
                              bool need_radius) {
  const Feature* f = object.FindFeature(name);
  if (f == nullptr) {
    throw InputError("object '" + object.name + "': features." + name + " is missing");
  }
  if (need_radius && !f->radius_mm) {
    throw InputError("object '" + object.name + "': features." + name +
                     ".radius is missing");
  }
  return *f;
}

}  // namespace

void TcpMotionOptions::Check() const {
  CHECK_OPTION("TcpMotionOptions", frames_per_direction, frames_per_direction >= 1);
  CHECK_OPTION("TcpMotionOptions", positions, positions >= 1 && positions <= 8);
  CHECK_OPTION("TcpMotionOptions", repeats, repeats >= 1);
  CHECK_OPTION("TcpMotionOptions", min_tilt_deg, min_tilt_deg >= 0);
  CHECK_OPTION("TcpMotionOptions", max_tilt_deg,
               max_tilt_deg >= min_tilt_deg && max_tilt_deg < 60);
}

void CalibrationMotionOptions::Check() const {
  CHECK_OPTION("CalibrationMotionOptions", frames, frames >= 1);
}

std::vector<Eigen::Vector3d> ProbingDirections() {
  std::vector<Eigen::Vector3d> dirs;
  dirs.push_back(Eigen::Vector3d::UnitZ());
  const double elevation = 40.0 * kRadPerDeg;
  for (int k = 0; k < 8; ++k) {
    const double azimuth = k * M_PI / 4;
    dirs.emplace_back(std::cos(elevation) * std::cos(azimuth),
                      std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  }
  return dirs;
}

std::vector<SimFrame> MakeTcpMotion(const ObjectModel& reference,
                                    const ObjectModel& tool,
                                    const TcpMotionOptions& options) {
  options.Check();
  const Feature& sphere = RequireFeature(reference, "sphere", true);
  const Feature& tcp_feature = RequireFeature(tool, "tcp", false);
  const double radius_mm = *sphere.radius_mm;
  const Eigen::Vector3d tcp_tool = tcp_feature.xyz;

  // The spike points from the middle of the tool's targets to its tip.
  Eigen::Vector3d body_centre = Eigen::Vector3d::Zero();
  for (const Target& t : tool.targets) body_centre += t.xyz;
  if (!tool.targets.empty()) body_centre /= tool.targets.size();
  const Eigen::Vector3d spike_axis_tool = (tcp_tool - body_centre).normalized();

  std::mt19937_64 rng(options.seed * 104729 + 3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const std::vector<Eigen::Vector3d> directions = ProbingDirections();

  std::vector<SimFrame> frames;
  int frame_index = 0;
  double time_s = 0.0;
  const double dt = 1.0 / options.frame_rate_hz;

  for (int p = 0; p < options.positions; ++p) {
    // Position 1 near the volume centre, the others farther out, on a ring.
    Eigen::Vector3d origin = options.volume_centre_mm + Eigen::Vector3d(0, 0, -100);
    if (p > 0) {
      const double az = -0.6 + 2 * M_PI * (p - 1) / std::max(1, options.positions - 1);
      origin = options.volume_centre_mm +
               Eigen::Vector3d(420 * std::cos(az), 420 * std::sin(az), -260);
    }
    const double yaw_deg = 25.0 - 55.0 * p + 10 * uni(rng);
    // A tripod is never quite level.
    const Eigen::Quaterniond R_world_ref =
        Eigen::Quaterniond(
            Eigen::AngleAxisd(yaw_deg * kRadPerDeg, Eigen::Vector3d::UnitZ())) *
        SmallRotation(rng, 1.0);
    const Rigid3d T_world_ref(R_world_ref, origin);
    const Eigen::Vector3d sphere_world = T_world_ref * sphere.xyz;

    // The side direction pointing most directly away from the robot base is
    // out of reach.
    const Eigen::Vector3d away =
        Eigen::Vector3d(sphere_world.x(), sphere_world.y(), 0).normalized();
    int unreachable = 1;
    double best = -2;
    for (int d = 1; d < 9; ++d) {
      const Eigen::Vector3d n = R_world_ref * directions[d];
      const double a = Eigen::Vector3d(n.x(), n.y(), 0).normalized().dot(away);
      if (a > best) {
        best = a;
        unreachable = d;
      }
    }

    // The robot program of this position: one tool orientation per direction.
    struct Approach {
      int direction;  // 1-based as in the paper
      Eigen::Vector3d normal_world;
      Eigen::Quaterniond R_world_tool;
    };
    std::vector<Approach> program;
    for (int d = 0; d < 9; ++d) {
      if (d == unreachable) continue;
      const Eigen::Vector3d n = R_world_ref * directions[d];
      Eigen::Vector3d e1, e2;
      OrthonormalBasis(n, &e1, &e2);
      const double tilt = (options.min_tilt_deg +
                           (options.max_tilt_deg - options.min_tilt_deg) * uni(rng)) *
                          kRadPerDeg;
      const double azimuth = 2 * M_PI * uni(rng);
      const Eigen::Vector3d spike_world =
          (std::cos(tilt) * (-n) +
           std::sin(tilt) * (std::cos(azimuth) * e1 + std::sin(azimuth) * e2))
              .normalized();
      const double roll = (-60.0 + 120.0 * uni(rng)) * kRadPerDeg;
      const Eigen::Quaterniond R_world_tool =
          Eigen::Quaterniond(Eigen::AngleAxisd(roll, spike_world)) *
          Eigen::Quaterniond::FromTwoVectors(spike_axis_tool, spike_world);
      program.push_back({d + 1, n, R_world_tool});
    }

    for (int r = 0; r < options.repeats; ++r) {
      for (const Approach& a : program) {
        // The robot returns to the taught pose only to its repeatability: the
        // tool's orientation differs slightly and the tip lands on a slightly
        // different point of the sphere.
        const Eigen::Quaterniond R_repeat =
            SmallRotation(rng, options.repeatability_mm / 150.0 / kRadPerDeg) *
            a.R_world_tool;
        const Eigen::Vector3d n_repeat =
            (a.normal_world + GaussVector(rng, options.repeatability_mm / radius_mm))
                .normalized();
        for (int f = 0; f < options.frames_per_direction; ++f) {
          std::normal_distribution<double> jitter(0.0, options.contact_jitter_mm);
          const Eigen::Vector3d n_frame =
              (n_repeat + GaussVector(rng, options.contact_jitter_mm / radius_mm))
                  .normalized();
          const Eigen::Vector3d contact_world =
              sphere_world + (radius_mm + jitter(rng)) * n_frame;
          const Eigen::Quaterniond R_frame =
              SmallRotation(rng, options.vibration_deg) * R_repeat;
          // The tool's tip (the TCP) is at the contact point.
          const Eigen::Vector3d t = contact_world - R_frame * tcp_tool +
                                    GaussVector(rng, options.vibration_mm);
          SimFrame sf;
          sf.info.frame = frame_index++;
          sf.info.time = time_s;
          sf.info.tags = {{"position", TagValue::Integer(p + 1)},
                          {"repeat", TagValue::Integer(r + 1)},
                          {"direction", TagValue::Integer(a.direction)}};
          sf.T_world_object[reference.name] = T_world_ref;
          sf.T_world_object[tool.name] = Rigid3d(R_frame, t);
          frames.push_back(std::move(sf));
          time_s += dt;
        }
        time_s += 4.0;  // the robot moves to the next direction
      }
    }
    time_s += 60.0;  // the tripod is moved
  }
  return frames;
}

std::vector<SimFrame> MakeCalibrationMotion(const ObjectModel& object,
                                            const CalibrationMotionOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed * 15485863 + 5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<SimFrame> frames;
  for (int i = 0; i < options.frames; ++i) {
    const Eigen::Vector3d position =
        options.volume_centre_mm + options.half_extent_mm.cwiseProduct(
                                       Eigen::Vector3d(uni(rng), uni(rng), uni(rng)));
    // Tilt the top face up to max_tilt in a random direction, any yaw: every
    // side face is seen by some camera and the whole image area is covered
    // over the sequence.
    const double tilt = std::acos(
        1 - (1 - std::cos(options.max_tilt_deg * kRadPerDeg)) * (0.5 + 0.5 * uni(rng)));
    const double tilt_azimuth = M_PI * uni(rng);
    const double yaw = M_PI * uni(rng);
    const Eigen::Vector3d tilt_axis(std::cos(tilt_azimuth), std::sin(tilt_azimuth), 0);
    const Eigen::Quaterniond R =
        Eigen::Quaterniond(Eigen::AngleAxisd(tilt, tilt_axis)) *
        Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    SimFrame sf;
    sf.info.frame = i;
    sf.info.time = i / options.frame_rate_hz;
    sf.T_world_object[object.name] = Rigid3d(R, position);
    frames.push_back(std::move(sf));
  }
  return frames;
}

}  // namespace retrotrack
