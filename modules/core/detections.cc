#include "modules/core/detections.h"

#include <limits>

#include "modules/core/errors.h"

namespace retrotrack {

namespace {

const std::vector<std::string> kDetectionColumns = {
    "camera",  "frame",    "u",        "v",        "name",      "diameter_px", "peak",
    "quality", "sigma_px", "major_px", "minor_px", "angle_deg", "deblended"};

// Values after the position: an absent column leaves the default, an empty
// field is an unknown value (NaN), as FormatFixed writes one.
void ReadOptionalNumber(const CsvReader& csv, const std::vector<std::string>& fields,
                        int column, const char* name, double* value) {
  if (column < 0) return;
  *value = fields[column].empty() ? std::numeric_limits<double>::quiet_NaN()
                                  : csv.ParseDouble(fields[column], name);
}

}  // namespace

DetectionsWriter::DetectionsWriter(const std::string& path)
    : csv_(path, kDetectionColumns) {}

void DetectionsWriter::Write(const Detection& d) {
  csv_.WriteRow({d.camera, std::to_string(d.frame), FormatFixed(d.u, 4),
                 FormatFixed(d.v, 4), d.name, FormatFixed(d.diameter_px, 2),
                 FormatFixed(d.peak, 0), FormatFixed(d.quality, 3),
                 FormatFixed(d.sigma_px, 4), FormatFixed(d.major_px, 2),
                 FormatFixed(d.minor_px, 2), FormatFixed(d.angle_deg, 1),
                 d.deblended ? "1" : "0"});
}

void DetectionsWriter::Close() { csv_.Close(); }

std::vector<Detection> ReadDetections(const std::string& path) {
  CsvReader csv(path);
  const int camera = csv.RequireColumn("camera");
  const int frame = csv.RequireColumn("frame");
  const int u = csv.RequireColumn("u");
  const int v = csv.RequireColumn("v");
  const int name = csv.RequireColumn("name");
  const int diameter = csv.RequireColumn("diameter_px");
  const int peak = csv.RequireColumn("peak");
  const int quality = csv.RequireColumn("quality");
  const int sigma = csv.Column("sigma_px");
  const int major = csv.Column("major_px");
  const int minor = csv.Column("minor_px");
  const int angle = csv.Column("angle_deg");
  const int deblended = csv.Column("deblended");

  std::vector<Detection> detections;
  std::vector<std::string> fields;
  while (csv.Next(&fields)) {
    Detection d;
    d.camera = fields[camera];
    if (d.camera.empty()) {
      throw FormatError(path + ": line " + std::to_string(csv.line()) +
                        ": column camera: empty");
    }
    const long long f = csv.ParseInteger(fields[frame], "frame");
    if (f < 0 || f > std::numeric_limits<int>::max()) {
      throw FormatError(path + ": line " + std::to_string(csv.line()) +
                        ": column frame: expected a non-negative frame number");
    }
    d.frame = static_cast<int>(f);
    d.u = csv.ParseDouble(fields[u], "u");
    d.v = csv.ParseDouble(fields[v], "v");
    d.name = fields[name];
    ReadOptionalNumber(csv, fields, diameter, "diameter_px", &d.diameter_px);
    ReadOptionalNumber(csv, fields, peak, "peak", &d.peak);
    ReadOptionalNumber(csv, fields, quality, "quality", &d.quality);
    ReadOptionalNumber(csv, fields, sigma, "sigma_px", &d.sigma_px);
    ReadOptionalNumber(csv, fields, major, "major_px", &d.major_px);
    ReadOptionalNumber(csv, fields, minor, "minor_px", &d.minor_px);
    ReadOptionalNumber(csv, fields, angle, "angle_deg", &d.angle_deg);
    if (deblended >= 0 && !fields[deblended].empty()) {
      d.deblended = csv.ParseInteger(fields[deblended], "deblended") != 0;
    }
    detections.push_back(std::move(d));
  }
  return detections;
}

}  // namespace retrotrack
