// Stand-alone executable of the TCP Monte Carlo (also `retrotrack bench tcp`).
#include "apps/tcp_command.h"

int main(int argc, char** argv) { return retrotrack::RunBenchTcp(argc, argv); }
