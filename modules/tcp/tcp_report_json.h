// The one place where a TCP calibration (tcp_solution.h) becomes the report
// file's JSON (spec section 8, modules/core/tcp_report.h): every key and its
// unit are chosen here, nowhere in the solvers.
#pragma once

#include "modules/core/tcp_report.h"
#include "modules/tcp/tcp_solution.h"

namespace retrotrack {

// The report to write with WriteTcpReport.
TcpReport ToTcpReport(const TcpCalibration& calibration);

}  // namespace retrotrack
