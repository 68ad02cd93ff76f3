// `retrotrack tcp` (spec section 9): the TCP of a tool from a pose log.
#pragma once

namespace retrotrack {

// argv[0] is the command's name; exit codes 0 ok, 1 failure, 2 usage error.
int RunTcp(int argc, char** argv);

}  // namespace retrotrack
