// `retrotrack tcp` (spec section 9): the TCP of a tool from a pose log, and
// the flags and set-up it shares with `retrotrack run`.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "modules/core/object.h"
#include "modules/tcp/tcp_calibration.h"
#include "modules/tcp/tcp_from_pose_log.h"
#include "modules/tcp/tcp_options.h"

namespace retrotrack {

// argv[0] is the command's name; exit codes 0 ok, 1 failure, 2 usage error.
int RunTcp(int argc, char** argv);

// The flags of the TCP solve: --tool, --reference, --radius, --method,
// --sphere, --group-by, --expected, --alpha, --bootstrap, --seed.
struct TcpSolveFlags {
  std::string tool;
  std::string reference;
  std::optional<double> radius_mm;
  TcpOptions tcp;  // --method, --sphere, --alpha, --bootstrap, --seed
  std::string group_by;
  std::string expected;
};

void AddTcpSolveFlags(CLI::App& app, TcpSolveFlags* f, bool tool_required);

// The solve's input and options for the pose log `source`: the reference's
// sphere (and radius) from `objects`. Throws UsageError for flags out of
// range, InputError for a reference without a sphere.
void PrepareTcp(const TcpSolveFlags& f, const std::vector<ObjectModel>& objects,
                const std::vector<std::string>& object_files, const std::string& source,
                TcpPoseLogInput* input, TcpOptions* options);

// After a solve: the warnings on stderr (whatever --quiet), the groups that
// failed (the first few, and a count). Returns kExitFailure when --group-by
// made groups and every one failed, else kExitOk. `command` is "tcp" or "run".
int ReportTcpOutcome(const TcpCalibration& calibration, const std::string& command);

}  // namespace retrotrack
