// SIGINT and SIGTERM as a clean stop (issue 15). The commands install the
// handler; the long loops (the frame pipeline, tracking from logs, the
// bundle adjustment, rendering) call ThrowIfInterrupted() between frames or
// iterations, so that a stop unwinds like an error: the outputs' destructors
// keep their partial files (modules/core/output_file.h) and the command says
// what was written. A second signal ends the process at once.
#pragma once

namespace retrotrack {

// Installs the handler for SIGINT and SIGTERM (idempotent).
void InstallInterruptHandler();

// True once a signal arrived.
bool Interrupted();

// The signal's number, or 0.
int InterruptSignal();

// Throws InterruptedError when a signal arrived.
void ThrowIfInterrupted();

}  // namespace retrotrack
