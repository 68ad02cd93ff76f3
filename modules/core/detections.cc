#include "modules/core/detections.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "modules/core/errors.h"
#include "modules/core/file_kind.h"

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
  CsvReader csv(path, kDetectionsLogKind);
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

// One log: its reader and columns, and where its runs of rows of one frame
// begin. In frame order (each run's frame above the last's): a checkpoint
// every kCheckpointRuns-th run and a cursor at the run after the last one
// read. Out of order: every run, with its rows, and `order` sorting the runs
// by frame (stable: a frame's runs in file order).
struct DetectionsFrameReader::File {
  struct Run {
    long long offset;  // of the run's first row
    int line;          // line() before that row
    int frame;
  };
  explicit File(const std::string& path)
      : csv(path, kDetectionsLogKind),
        columns(csv),
        start(csv.Tell()),
        start_line(csv.line()) {}
  CsvReader csv;
  DetectionColumns columns;
  long long start;  // of the first row
  int start_line;
  bool ordered = true;
  std::vector<Run> runs;   // ordered: the checkpoints; else every run
  std::vector<int> rows;   // unordered: rows of each run
  std::vector<int> order;  // unordered: runs by frame
  Run cursor{0, 0, -1};    // ordered: the next run to read; frame -1: none
                           // yet, INT_MAX: the end of the file
  int before = -1;         // ordered: the frame of the run before the cursor

  // Unordered: [first, last) of the frame's runs in `order`.
  std::pair<size_t, size_t> Find(int frame) const {
    const auto lo = std::lower_bound(order.begin(), order.end(), frame,
                                     [&](int k, int f) { return runs[k].frame < f; });
    auto hi = lo;
    while (hi != order.end() && runs[*hi].frame == frame) ++hi;
    return {static_cast<size_t>(lo - order.begin()),
            static_cast<size_t>(hi - order.begin())};
  }
};

DetectionsFrameReader::DetectionsFrameReader(const std::vector<std::string>& paths,
                                             const std::vector<std::string>& cameras)
    : cameras_(cameras) {
  std::vector<std::string> fields;
  for (const std::string& path : paths) {
    auto file = std::make_unique<File>(path);
    // Checkpoints while the frames ascend; at the first that does not, the
    // file is read again keeping every run.
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        if (file->ordered) break;
        file->runs.clear();
        file->csv.Seek(file->start, file->start_line);
      }
      int run_frame = -1;
      long long run_count = 0;
      while (true) {
        const long long offset = file->csv.Tell();
        const int line = file->csv.line();
        if (!file->csv.Next(&fields)) break;
        const int frame = ParseFrame(file->csv, file->columns, fields);
        if (run_count == 0 || frame != run_frame) {
          if (pass == 0) {
            if (run_count > 0 && frame < run_frame) {
              file->ordered = false;
              break;
            }
            if (run_count % kCheckpointRuns == 0)
              file->runs.push_back({offset, line, frame});
            frames_.Add(frame);
          } else {
            file->runs.push_back({offset, line, frame});
            file->rows.push_back(0);
          }
          run_frame = frame;
          ++run_count;
        }
        if (pass == 1) ++file->rows.back();
      }
    }
    if (!file->ordered) {
      for (const File::Run& run : file->runs) frames_.Add(run.frame);
      file->order.resize(file->runs.size());
      for (size_t i = 0; i < file->order.size(); ++i)
        file->order[i] = static_cast<int>(i);
      const auto& runs = file->runs;
      std::stable_sort(file->order.begin(), file->order.end(),
                       [&](int a, int b) { return runs[a].frame < runs[b].frame; });
    }
    file->runs.shrink_to_fit();
    file->rows.shrink_to_fit();
    files_.push_back(std::move(file));
  }
}

DetectionsFrameReader::~DetectionsFrameReader() = default;

int DetectionsFrameReader::unordered_files() const {
  int n = 0;
  for (const auto& file : files_) n += !file->ordered;
  return n;
}

void DetectionsFrameReader::AddRow(const Detection& d,
                                   std::vector<CameraDetections>* images, int* last) {
  // Rows of one camera come together: look it up once per change.
  if (*last < 0 || d.camera != cameras_[*last]) {
    *last = -1;
    for (size_t c = 0; c < cameras_.size(); ++c) {
      if (cameras_[c] == d.camera) *last = static_cast<int>(c);
    }
  }
  if (*last < 0) {
    ++unknown_camera_rows_;
    if (std::find(unknown_cameras_.begin(), unknown_cameras_.end(), d.camera) ==
        unknown_cameras_.end()) {
      unknown_cameras_.push_back(d.camera);
    }
    return;
  }
  CameraDetections& image = (*images)[*last];
  image.status = CameraDetections::Status::kOk;
  image.blobs.push_back(d);
}

void DetectionsFrameReader::Read(int frame, std::vector<CameraDetections>* images) {
  images->resize(cameras_.size());
  for (CameraDetections& image : *images) {
    image.status = CameraDetections::Status::kMissing;
    image.blobs.clear();
  }
  if (!frames_.Contains(frame)) return;
  std::vector<std::string> fields;
  Detection d;
  const auto changed = [](const CsvReader& csv) {
    return IoError(csv.path() + ": changed while being read (line " +
                   std::to_string(csv.line()) + ")");
  };
  for (const auto& file : files_) {
    int last = -1;
    if (!file->ordered) {
      const auto [first, end] = file->Find(frame);
      for (size_t k = first; k < end; ++k) {
        const size_t run_index = static_cast<size_t>(file->order[k]);
        const File::Run& run = file->runs[run_index];
        file->csv.Seek(run.offset, run.line);
        for (int r = 0; r < file->rows[run_index]; ++r) {
          if (!file->csv.Next(&fields)) throw changed(file->csv);
          ParseDetection(file->csv, file->columns, fields, &d);
          AddRow(d, images, &last);
        }
      }
      continue;
    }
    // In frame order: from the cursor when it is at or before the frame and
    // no checkpoint lies between, else from the last checkpoint at or before.
    const auto& runs = file->runs;
    auto after =
        std::upper_bound(runs.begin(), runs.end(), frame,
                         [](int f, const File::Run& r) { return f < r.frame; });
    if (after == runs.begin()) continue;  // the file starts after the frame
    const File::Run& checkpoint = *std::prev(after);
    File::Run& cursor = file->cursor;
    // Between the run before the cursor and the cursor: the file has no
    // rows of the frame (a node that dropped out, or past its end).
    if (file->before < frame && frame < cursor.frame) continue;
    if (cursor.frame >= checkpoint.frame && cursor.frame <= frame) {
      if (file->csv.Tell() != cursor.offset) file->csv.Seek(cursor.offset, cursor.line);
    } else {
      file->csv.Seek(checkpoint.offset, checkpoint.line);
    }
    int seen = -1;  // the frame of the last row read
    while (true) {
      const long long offset = file->csv.Tell();
      const int line = file->csv.line();
      if (!file->csv.Next(&fields)) {
        cursor = {offset, line, std::numeric_limits<int>::max()};
        file->before = seen;
        break;
      }
      const int f = ParseFrame(file->csv, file->columns, fields);
      if (f > frame) {
        cursor = {offset, line, f};
        file->before = seen;
        break;
      }
      seen = f;
      if (f < frame) continue;
      ParseDetection(file->csv, file->columns, fields, &d);
      AddRow(d, images, &last);
    }
  }
}

}  // namespace retrotrack
