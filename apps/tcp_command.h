// `retrotrack tcp` (spec section 9): the TCP of a tool from a pose log, and
// `retrotrack bench tcp`, the Monte Carlo of the TCP methods (bench/).
#pragma once

namespace retrotrack {

// argv[0] is the command's name; exit codes 0 ok, 1 failure, 2 usage error.
int RunTcp(int argc, char** argv);

// The Monte Carlo of bench/tcp_monte_carlo.cc: TCP error against pose noise,
// cone angle and frame count for every method, printed as a table.
int RunBenchTcp(int argc, char** argv);

}  // namespace retrotrack
