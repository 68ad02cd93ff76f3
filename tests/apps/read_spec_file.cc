// read_spec_file KIND FILE: reads one file of the spec's formats through its
// reader in modules/core (ReadSpecFile, fuzz/read_format.h, as the fuzz
// targets do), with the commands' own error handling (RunCommand:
// one line on stderr, exit 1 for bad data, 2 for bad usage). The
// malformed-input catalogue (malformed_inputs.sh) gives it the formats no
// command reads (truth, TCP report, network check, TUM), and most of its
// faults of the others, each file alone (a command needs a dataset, a
// network or objects beside the broken file).
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "fuzz/read_format.h"

int main(int argc, char** argv) {
  using namespace retrotrack;
  std::string kind, path;
  CLI::App app{"Reads a file of one of the formats of docs/FORMATS.md",
               "read_spec_file"};
  app.add_option("KIND", kind, "the format, as in fuzz/readers.txt")
      ->required()
      ->check(CLI::IsMember(SpecFormats()));
  app.add_option("FILE", path, "the file")->required();
  return RunCommand(app, argc, argv, [&] {
    std::printf("%s: %s\n", path.c_str(), ReadSpecFile(kind, path).c_str());
    return kExitOk;
  });
}
