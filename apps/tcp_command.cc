#include "apps/tcp_command.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "modules/core/errors.h"
#include "modules/core/object.h"
#include "modules/core/pose_log.h"
#include "modules/core/provenance.h"
#include "modules/core/tcp_report.h"
#include "modules/tcp/tcp_calibration.h"
#include "modules/tcp/tcp_from_pose_log.h"
#include "modules/tcp/tcp_report_json.h"

namespace retrotrack {

namespace {

std::vector<std::string> SplitComma(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

Eigen::Vector3d ParseExpected(const std::string& text) {
  const std::vector<std::string> parts = SplitComma(text);
  Eigen::Vector3d v;
  if (parts.size() != 3) {
    throw UsageError("--expected: expected X,Y,Z (mm), got '" + text + "'");
  }
  for (int i = 0; i < 3; ++i) {
    size_t used = 0;
    try {
      v[i] = std::stod(parts[i], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != parts[i].size() || !std::isfinite(v[i])) {
      throw UsageError("--expected: '" + parts[i] + "' is not a number");
    }
  }
  return v;
}

struct TcpCommandOptions {
  std::string poses_path;
  TcpSolveFlags solve;
  std::vector<std::string> object_files;
  std::string out_path;
  bool quiet = false;
  std::string noise;            // "MM,DEG": add tracking noise (simulation)
  double noise_outliers = 0.0;  // fraction of tool poses off by 1.5 mm
};

// The flags TcpOptions::Check would reject, with the flag's name.
void CheckFlags(const TcpSolveFlags& o, const TcpOptions& options) {
  const auto& names = TcpMethodNames();
  if (std::find(names.begin(), names.end(), options.method) == names.end()) {
    throw UsageError("--method: unknown method '" + options.method +
                     "' (expected contact, contact_sphere, lsq, paper1, paper2 or "
                     "paper2_z3)");
  }
  if (o.reference.empty() &&
      (options.method == "paper2" || options.method == "paper2_z3" ||
       options.method == "contact_sphere")) {
    throw UsageError("--method " + options.method +
                     ": needs --reference (a sphere on an object)");
  }
  if (!(options.radius_mm >= 0.0 && std::isfinite(options.radius_mm))) {
    throw UsageError("--radius: must be a finite number >= 0 (mm)");
  }
  if (!(options.family_alpha > 0.0 && options.family_alpha < 1.0)) {
    throw UsageError("outlier test alpha must be in (0, 1)");
  }
  if (options.bootstrap_samples < 0) throw UsageError("bootstrap samples must be >= 0");
  if (options.sphere != "auto" && options.sphere != "file" &&
      options.sphere != "estimate") {
    throw UsageError("--sphere: expected auto, file or estimate, got '" +
                     options.sphere + "'");
  }
  if (options.method == "contact_sphere" && options.sphere == "file") {
    throw UsageError(
        "--method contact_sphere estimates the sphere: not with --sphere file");
  }
}

// The reference's sphere centre (and, unless --radius, its radius) from the
// objects.
void FindReferenceSphere(const TcpSolveFlags& o,
                         const std::vector<ObjectModel>& objects,
                         const std::vector<std::string>& object_files,
                         TcpPoseLogInput* input, TcpOptions* options) {
  bool found = false;
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name != o.reference) continue;
    found = true;
    const Feature* sphere = objects[i].FindFeature("sphere");
    if (sphere == nullptr || !sphere->radius_mm) {
      throw InputError(object_files[i] +
                       ": features.sphere with a radius is missing (" +
                       "needed for --reference " + o.reference + ")");
    }
    input->sphere_centre_reference = sphere->xyz;
    if (!o.radius_mm) options->radius_mm = *sphere->radius_mm;
  }
  if (!found) {
    throw UsageError("--reference " + o.reference +
                     ": no --object file defines an object of that name");
  }
}

// --noise MM,DEG and --noise-outliers as tracking noise, none without them.
std::optional<TrackingNoiseOptions> NoiseOf(const TcpCommandOptions& o) {
  if (o.noise.empty() && !(o.noise_outliers > 0)) return std::nullopt;
  TrackingNoiseOptions noise;
  noise.sigma_mm = 0;
  noise.sigma_deg = 0;
  if (!o.noise.empty()) {
    const std::vector<std::string> parts = SplitComma(o.noise);
    try {
      if (parts.size() != 2) throw std::invalid_argument("count");
      noise.sigma_mm = std::stod(parts[0]);
      noise.sigma_deg = std::stod(parts[1]);
    } catch (const std::exception&) {
      throw UsageError("--noise: expected MM,DEG, got '" + o.noise + "'");
    }
  }
  noise.outlier_fraction = o.noise_outliers;
  noise.seed = o.solve.tcp.seed;
  if (!(noise.sigma_mm >= 0.0) || !(noise.sigma_deg >= 0.0)) {
    throw UsageError("tracking noise: sigmas and outlier size must be >= 0");
  }
  if (!(noise.outlier_fraction >= 0.0 && noise.outlier_fraction <= 1.0)) {
    throw UsageError("tracking noise: outlier fraction must be in [0, 1]");
  }
  return noise;
}

int Run(const TcpCommandOptions& o) {
  std::vector<ObjectModel> objects;
  for (const std::string& file : o.object_files)
    objects.push_back(ReadObjectFile(file));
  TcpPoseLogInput input;
  TcpOptions options;
  PrepareTcp(o.solve, objects, o.object_files, o.poses_path, &input, &options);

  std::vector<PoseRecord> log = ReadPoseLog(o.poses_path);
  // What-if: the log as an optical tracker with this noise would have
  // recorded it (for simulated true poses, or to test a recording's margin).
  input.noise = NoiseOf(o);
  std::string noise_note;
  if (input.noise) {
    // A TCP of perturbed poses must not pass for one of the recording.
    const TrackingNoiseOptions& n = *input.noise;
    noise_note =
        "this TCP is of the log with simulated tracking noise added (--noise " +
        (o.noise.empty() ? std::string("0,0") : o.noise) +
        (n.outlier_fraction > 0
             ? ", --noise-outliers " + std::to_string(n.outlier_fraction)
             : std::string()) +
        ", seed " + std::to_string(n.seed) + "), not of the poses as recorded";
    AddProvenanceNote("noise", {{"sigma_mm", n.sigma_mm},
                                {"sigma_deg", n.sigma_deg},
                                {"outlier_fraction", n.outlier_fraction},
                                {"seed", n.seed},
                                {"note", noise_note}});
  }
  const TcpCalibration calibration =
      CalibrateTcpFromPoseLog(std::move(log), input, options);
  CreateParent(o.out_path);
  WriteTcpReport(o.out_path, ToTcpReport(calibration));
  if (!o.quiet) {
    std::cout << FormatTcpSummary(calibration);
    if (!noise_note.empty()) std::cout << "note: " << noise_note << "\n";
    std::cout << "wrote " << o.out_path << "\n";
  }
  return ReportTcpOutcome(calibration, "tcp");
}

}  // namespace

int ReportTcpOutcome(const TcpCalibration& c, const std::string& command) {
  const std::string prefix = "retrotrack " + command + ": ";
  for (const std::string& w : c.warnings) {
    std::cerr << prefix << "warning: " << OneLine(w) << "\n";
  }
  int failed = 0;
  for (const TcpGroupSolution& g : c.groups) {
    if (!g.error) continue;
    if (++failed <= 5) {
      std::cerr << prefix << "group " << TagsToString(g.tags) << " (" << g.num_frames
                << " frames) failed: " << OneLine(*g.error) << "\n";
    }
  }
  if (failed > 5)
    std::cerr << prefix << "... and " << failed - 5 << " more groups failed\n";
  if (!c.groups.empty() && failed == static_cast<int>(c.groups.size())) {
    std::cerr
        << prefix << "every one of the " << failed
        << " groups of --group-by failed (the all-frames solution is in the report)\n";
    return kExitFailure;
  }
  return kExitOk;
}

void AddTcpSolveFlags(CLI::App& app, TcpSolveFlags* f, bool tool_required) {
  auto* tool = app.add_option("--tool", f->tool, "name of the tool object in the log");
  if (tool_required) tool->required();
  auto* reference = app.add_option(
      "--reference", f->reference,
      "name of the reference object carrying the sphere (needs --object)");
  app.add_option("--radius", f->radius_mm,
                 "contact radius in mm (default: the reference sphere's radius, or 0 "
                 "without --reference)");
  app.add_option("--method", f->tcp.method,
                 "recommended estimate: contact, contact_sphere, lsq, paper1, paper2, "
                 "paper2_z3")
      ->capture_default_str();
  app.add_option(
         "--sphere", f->tcp.sphere,
         "with --reference, where the sphere's centre comes from: auto (also "
         "estimated from the probing, the file's tested against it, the recommended "
         "contact TCP takes the estimate when the file fails), file, estimate")
      ->capture_default_str()
      ->needs(reference);
  app.add_option(
      "--group-by", f->group_by,
      "tags, comma-separated: one solution per group (e.g. position,repeat)");
  app.add_option("--expected", f->expected,
                 "known TCP X,Y,Z (mm): adds an error table");
  app.add_option("--alpha", f->tcp.family_alpha,
                 "family-wise alpha of the outlier tests")
      ->capture_default_str();
  app.add_option("--bootstrap", f->tcp.bootstrap_samples,
                 "bootstrap resamples (0: none)")
      ->capture_default_str();
  app.add_option("--seed", f->tcp.seed, "seed of RANSAC, bootstrap and --noise")
      ->capture_default_str();
}

void PrepareTcp(const TcpSolveFlags& f, const std::vector<ObjectModel>& objects,
                const std::vector<std::string>& object_files, const std::string& source,
                TcpPoseLogInput* input, TcpOptions* options) {
  *options = f.tcp;
  options->group_by = SplitComma(f.group_by);
  if (!f.expected.empty()) options->expected_tcp = ParseExpected(f.expected);
  input->source = source;
  input->tool = f.tool;
  input->reference = f.reference;
  if (!f.reference.empty())
    FindReferenceSphere(f, objects, object_files, input, options);
  if (f.radius_mm) options->radius_mm = *f.radius_mm;
  CheckFlags(f, *options);
  options->Check(!f.reference.empty());
}

int RunTcp(int argc, char** argv) {
  TcpCommandOptions o;
  CLI::App app{
      "TCP of a tool from a pose log (spec section 8). With --reference, the tool's "
      "tip "
      "touches the reference object's sphere; without, the contact point is fixed in "
      "world (--radius 0: pivot calibration in a divot).",
      "retrotrack tcp"};
  app.add_option("poses", o.poses_path, "pose log (CSV, spec section 7)")->required();
  AddTcpSolveFlags(app, &o.solve, /*tool_required=*/true);
  app.add_option("--object", o.object_files,
                 "object files (the reference's, at least)");
  app.add_option("--out", o.out_path, "TCP report to write (JSON)")->required();
  AddQuietFlag(app, &o.quiet);
  auto* noise = app.add_option(
      "--noise", o.noise,
      "simulation: add tracking noise MM,DEG (1-sigma per axis) to the log first");
  app.add_option("--noise-outliers", o.noise_outliers,
                 "simulation: fraction of tool poses moved by 1.5 mm (with --noise)")
      ->needs(noise);
  SetHelpFooter(app, {"retrotrack tcp cell/poses.csv --tool artefact --reference cube "
                      "--object calib/cube.json \\\n      --out cell/tcp.json",
                      "retrotrack tcp poses.csv --tool artefact --reference cube "
                      "--object calib/cube.json \\\n      --group-by position,repeat "
                      "--expected=-41.612,-174.279,-145.913 --out tcp.json",
                      "retrotrack tcp testdata/pivot/poses.csv --tool pointer --radius "
                      "0 --method lsq --out pivot.json"});
  return RunCommand(app, argc, argv, [&] { return Run(o); });
}

}  // namespace retrotrack
