#include "modules/core/detections.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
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

namespace {

// The columns of a detections log (-1: absent, after the spec's eight).
struct DetectionColumns {
  int camera, frame, u, v, name, diameter, peak, quality;
  int sigma, major, minor, angle, deblended;

  explicit DetectionColumns(const CsvReader& csv)
      : camera(csv.RequireColumn("camera")),
        frame(csv.RequireColumn("frame")),
        u(csv.RequireColumn("u")),
        v(csv.RequireColumn("v")),
        name(csv.RequireColumn("name")),
        diameter(csv.RequireColumn("diameter_px")),
        peak(csv.RequireColumn("peak")),
        quality(csv.RequireColumn("quality")),
        sigma(csv.Column("sigma_px")),
        major(csv.Column("major_px")),
        minor(csv.Column("minor_px")),
        angle(csv.Column("angle_deg")),
        deblended(csv.Column("deblended")) {}
};

int ParseFrame(const CsvReader& csv, const DetectionColumns& columns,
               const std::vector<std::string>& fields) {
  const long long f = csv.ParseInteger(fields[columns.frame], "frame");
  if (f < 0 || f > std::numeric_limits<int>::max()) {
    throw FormatError(csv.path() + ": line " + std::to_string(csv.line()) +
                      ": column frame: expected a non-negative frame number");
  }
  return static_cast<int>(f);
}

void ParseDetection(const CsvReader& csv, const DetectionColumns& columns,
                    const std::vector<std::string>& fields, Detection* d) {
  d->camera = fields[columns.camera];
  if (d->camera.empty()) {
    throw FormatError(csv.path() + ": line " + std::to_string(csv.line()) +
                      ": column camera: empty");
  }
  d->frame = ParseFrame(csv, columns, fields);
  d->u = csv.ParseDouble(fields[columns.u], "u");
  d->v = csv.ParseDouble(fields[columns.v], "v");
  d->name = fields[columns.name];
  // Absent columns give the defaults (d may hold an earlier row).
  const Detection defaults;
  d->diameter_px = defaults.diameter_px;
  d->peak = defaults.peak;
  d->quality = defaults.quality;
  d->sigma_px = defaults.sigma_px;
  d->major_px = defaults.major_px;
  d->minor_px = defaults.minor_px;
  d->angle_deg = defaults.angle_deg;
  ReadOptionalNumber(csv, fields, columns.diameter, "diameter_px", &d->diameter_px);
  ReadOptionalNumber(csv, fields, columns.peak, "peak", &d->peak);
  ReadOptionalNumber(csv, fields, columns.quality, "quality", &d->quality);
  ReadOptionalNumber(csv, fields, columns.sigma, "sigma_px", &d->sigma_px);
  ReadOptionalNumber(csv, fields, columns.major, "major_px", &d->major_px);
  ReadOptionalNumber(csv, fields, columns.minor, "minor_px", &d->minor_px);
  ReadOptionalNumber(csv, fields, columns.angle, "angle_deg", &d->angle_deg);
  d->deblended = false;
  if (columns.deblended >= 0 && !fields[columns.deblended].empty()) {
    d->deblended = csv.ParseInteger(fields[columns.deblended], "deblended") != 0;
  }
}

double AsLogged(double value, int decimals) {
  if (!std::isfinite(value)) return value;
  const std::string text = FormatFixed(value, decimals);
  return text.empty() ? value : std::strtod(text.c_str(), nullptr);
}

}  // namespace

void RoundAsLogged(Detection* d) {
  d->u = AsLogged(d->u, 4);
  d->v = AsLogged(d->v, 4);
  d->diameter_px = AsLogged(d->diameter_px, 2);
  d->peak = AsLogged(d->peak, 0);
  d->quality = AsLogged(d->quality, 3);
  d->sigma_px = AsLogged(d->sigma_px, 4);
  d->major_px = AsLogged(d->major_px, 2);
  d->minor_px = AsLogged(d->minor_px, 2);
  d->angle_deg = AsLogged(d->angle_deg, 1);
}

std::vector<Detection> ReadDetections(const std::string& path) {
  CsvReader csv(path);
  const DetectionColumns columns(csv);
  std::vector<Detection> detections;
  std::vector<std::string> fields;
  while (csv.Next(&fields)) {
    Detection d;
    ParseDetection(csv, columns, fields, &d);
    detections.push_back(std::move(d));
  }
  return detections;
}

// One log: its reader, its columns and its runs of rows of one frame.
struct DetectionsFrameReader::File {
  struct Run {
    long long offset;  // of the run's first row
    int line;          // line() before that row
    int rows;
  };
  explicit File(const std::string& path) : csv(path), columns(csv) {}
  CsvReader csv;
  DetectionColumns columns;
  std::map<int, std::vector<Run>> runs;  // by frame
};

DetectionsFrameReader::DetectionsFrameReader(const std::vector<std::string>& paths,
                                             const std::vector<std::string>& cameras)
    : cameras_(cameras) {
  std::vector<std::string> fields;
  for (const std::string& path : paths) {
    auto file = std::make_unique<File>(path);
    File::Run run{file->csv.Tell(), file->csv.line(), 0};
    int run_frame = -1;
    while (true) {
      const long long offset = file->csv.Tell();
      const int line = file->csv.line();
      if (!file->csv.Next(&fields)) break;
      const int frame = ParseFrame(file->csv, file->columns, fields);
      if (frame != run_frame) {
        if (run.rows > 0) file->runs[run_frame].push_back(run);
        run = File::Run{offset, line, 0};
        run_frame = frame;
      }
      ++run.rows;
    }
    if (run.rows > 0) file->runs[run_frame].push_back(run);
    files_.push_back(std::move(file));
  }
}

DetectionsFrameReader::~DetectionsFrameReader() = default;

bool DetectionsFrameReader::HasFrame(int frame) const {
  for (const auto& file : files_) {
    if (file->runs.count(frame)) return true;
  }
  return false;
}

std::vector<int> DetectionsFrameReader::Frames() const {
  std::vector<int> frames;
  for (const auto& file : files_) {
    for (const auto& [frame, runs] : file->runs) frames.push_back(frame);
  }
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  return frames;
}

void DetectionsFrameReader::Read(int frame, std::vector<CameraDetections>* images) {
  images->resize(cameras_.size());
  for (CameraDetections& image : *images) {
    image.status = CameraDetections::Status::kMissing;
    image.blobs.clear();
  }
  std::vector<std::string> fields;
  Detection d;
  for (const auto& file : files_) {
    const auto it = file->runs.find(frame);
    if (it == file->runs.end()) continue;
    for (const File::Run& run : it->second) {
      file->csv.Seek(run.offset, run.line);
      int last = -1;
      for (int r = 0; r < run.rows; ++r) {
        if (!file->csv.Next(&fields)) {
          throw IoError(file->csv.path() + ": changed while being read (line " +
                        std::to_string(file->csv.line()) + ")");
        }
        ParseDetection(file->csv, file->columns, fields, &d);
        // Rows of one camera come together: look it up once per change.
        if (last < 0 || d.camera != cameras_[last]) {
          last = -1;
          for (size_t c = 0; c < cameras_.size(); ++c) {
            if (cameras_[c] == d.camera) last = static_cast<int>(c);
          }
        }
        if (last < 0) {
          ++unknown_camera_rows_;
          if (std::find(unknown_cameras_.begin(), unknown_cameras_.end(), d.camera) ==
              unknown_cameras_.end()) {
            unknown_cameras_.push_back(d.camera);
          }
          continue;
        }
        CameraDetections& image = (*images)[last];
        image.status = CameraDetections::Status::kOk;
        image.blobs.push_back(d);
      }
    }
  }
}

}  // namespace retrotrack
