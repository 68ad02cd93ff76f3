// TEMPORARY dev runner (removed before hand-back).
#include "apps/targets_command.h"
int main(int argc, char** argv) { return retrotrack::RunBenchCodes(argc, argv); }
