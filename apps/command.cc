#include "apps/command.h"

#include <cstdio>
#include <iostream>

#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

int RunCommand(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n"
              << "usage: " << app.get_name() << " --help\n";
    return kExitUsage;
  }
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    return kExitUsage;
  } catch (const OptionError& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": " << e.what() << "\n";
    return kExitFailure;
  }
}

void ProgressPrinter::Update(int done, int total, double elapsed_s) {
  if (quiet_) return;
  const bool last = done >= total;
  if (!last && elapsed_s - last_print_s_ < 0.5) return;
  last_print_s_ = elapsed_s;
  const double rate = elapsed_s > 0 ? done / elapsed_s : 0;
  const double left = rate > 0 ? (total - done) / rate : 0;
  std::fprintf(stderr, "\r%s: %d/%d frames, %.1f frames/s, %.0f s left   ",
               name_.c_str(), done, total, rate, left);
  if (last) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace retrotrack
