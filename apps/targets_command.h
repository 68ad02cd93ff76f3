// retrotrack targets: printable sheets of coded tiles, and new tile designs.
#pragma once

namespace retrotrack {

// retrotrack targets --object FILE... --out DIR
// retrotrack targets --new N --name NAME --out DIR [--object FILE...]
int RunTargets(int argc, char** argv);

}  // namespace retrotrack
