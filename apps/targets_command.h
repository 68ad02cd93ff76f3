// retrotrack targets: printable sheets of coded tiles, and new tile designs.
#pragma once

namespace retrotrack {

// retrotrack targets --object FILE... --out DIR
// retrotrack targets --new N --name NAME --out DIR [--object FILE...]
int RunTargets(int argc, char** argv);

// retrotrack bench codes [--scenes N] [--cameras N] [--seed N] [--threads N]
//   [--intrinsics-only] [--missed N] [--json]
// Naming on rendered views (bench/codes_bench.h); argv[0] is "codes".
// Exit code 1 when any name is wrong.
int RunBenchCodes(int argc, char** argv);

}  // namespace retrotrack
