// FormatTcpSummary (tcp_calibration.h): the calibration as a few lines of text.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "modules/tcp/tcp_calibration.h"
#include "modules/tcp/text_format.h"

namespace retrotrack {

namespace {

// One line per method: its TCP, RMS, rejections, and paper2's fitted radius.
void PrintMethods(const TcpMethodSolutions& methods, std::ostringstream* out) {
  for (const std::string& name : TcpMethodNames()) {
    const auto it = methods.find(name);
    if (it == methods.end()) continue;
    const TcpMethodSolution& m = it->second;
    char line[256];
    std::snprintf(line, sizeof(line), "  %-14s %10.4f %10.4f %10.4f", name.c_str(),
                  m.tcp_mm.x(), m.tcp_mm.y(), m.tcp_mm.z());
    *out << line;
    if (m.rms_mm) *out << "  rms " << Fixed(*m.rms_mm, 4) << " mm";
    if (m.rms_per_axis_mm) *out << " (" << Fixed(*m.rms_per_axis_mm, 4) << " per axis)";
    if (m.num_rejected_frames && *m.num_rejected_frames > 0) {
      *out << "  rejected " << *m.num_rejected_frames;
    }
    if (m.paper2)
      *out << "  fitted radius " << Fixed(m.paper2->fitted_radius_mm, 4) << " mm";
    *out << "\n";
  }
}

void PrintErrorTable(const Eigen::Vector3d& expected,
                     const std::vector<TcpErrorRow>& rows, std::ostringstream* out) {
  *out << "errors against expected " << VectorText(expected, 3) << " (mm):\n";
  char line[256];
  std::snprintf(line, sizeof(line), "  %-28s %-14s %9s %9s %9s %9s\n", "group",
                "method", "dx", "dy", "dz", "|e|");
  *out << line;
  for (const TcpErrorRow& row : rows) {
    std::snprintf(line, sizeof(line), "  %-28s %-14s %9.4f %9.4f %9.4f %9.4f\n",
                  row.group.c_str(), row.method.c_str(), row.error_mm.x(),
                  row.error_mm.y(), row.error_mm.z(), row.norm_mm);
    *out << line;
  }
}

}  // namespace

std::string FormatTcpSummary(const TcpCalibration& c) {
  std::ostringstream out;
  out << "tcp: tool " << c.tool;
  if (!c.reference.empty()) out << ", reference " << c.reference;
  out << ", radius " << Fixed(c.radius_mm, 3) << " mm";
  out << ", " << c.num_usable_frames << " of " << c.num_frames_in_log
      << " frames usable";
  out << "\n";
  out << "TCP (" << c.method << "): " << VectorText(c.tcp_mm, 4) << " mm";
  if (c.sigma_mm) out << "  1-sigma " << VectorText(*c.sigma_mm, 4) << " mm";
  if (c.sigma_mm && c.covariance_sigma_mm) {
    // The headline is the larger of the two per axis: say which it is.
    out << " (" << c.sigma_from;
    if (c.sigma_from != "covariance") {
      out << "; the covariance alone: " << VectorText(*c.covariance_sigma_mm, 4);
    }
    out << ")";
  }
  out << "\n";
  if (c.pivot_world_mm) {
    out << "pivot (world): " << VectorText(*c.pivot_world_mm, 4) << " mm\n";
  }
  PrintMethods(c.methods, &out);
  if (c.sphere) {
    out << "sphere (" << c.reference << " frame): file "
        << VectorText(c.sphere->file_mm, 4) << ", probing "
        << VectorText(c.sphere->estimate_mm, 4) << " mm: "
        << (std::find(c.warnings.begin(), c.warnings.end(), c.sphere->decision) !=
                    c.warnings.end()
                ? "see the warning on stderr"
                : c.sphere->decision)
        << "\n";
  }
  if (c.expected_tcp_mm) PrintErrorTable(*c.expected_tcp_mm, c.errors, &out);
  // The warnings go to stderr (the commands print them whatever --quiet).
  if (!c.reliable) out << "result flagged UNRELIABLE (see the warnings on stderr)\n";
  return out.str();
}

}  // namespace retrotrack
