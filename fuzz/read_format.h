// One file of docs/FORMATS.md read through its reader, the format named as in
// fuzz/readers.txt (images aside: their fuzz target reads them itself, and
// this library links modules/core alone, so that read_spec_file starts in
// milliseconds). The fuzz targets (reader_fuzzer.cc) and the
// malformed-input catalogue's read_spec_file (tests/apps) share it, so both
// drive the readers the same way the commands do.
#pragma once

#include <string>
#include <vector>

namespace retrotrack {

// object, network, dataset, truth, detections, pose_log, tcp_report,
// network_check, tum.
const std::vector<std::string>& SpecFormats();

// Reads `path` as `format` and uses every field a command would (a value the
// reader let through but that is unusable shows up here); returns a summary
// ("12 targets"). Throws what the reader throws; std::invalid_argument for a
// format not in SpecFormats().
std::string ReadSpecFile(const std::string& format, const std::string& path);

}  // namespace retrotrack
