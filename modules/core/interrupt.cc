#include "modules/core/interrupt.h"

#include <atomic>
#include <csignal>
#include <cstring>
#include <string>

#include "modules/core/errors.h"

namespace retrotrack {

namespace {

std::atomic<int> g_signal{0};

extern "C" void OnSignal(int signal) {
  g_signal.store(signal);
  // The next one takes the default action: a user can always kill it.
  std::signal(signal, SIG_DFL);
}

}  // namespace

void InstallInterruptHandler() {
  static const bool installed = [] {
    struct sigaction action;
    std::memset(&action, 0, sizeof(action));
    action.sa_handler = &OnSignal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    return true;
  }();
  (void)installed;
}

bool Interrupted() { return g_signal.load(std::memory_order_relaxed) != 0; }

int InterruptSignal() { return g_signal.load(); }

void ThrowIfInterrupted() {
  const int signal = g_signal.load(std::memory_order_relaxed);
  if (signal != 0) {
    throw InterruptedError(std::string("interrupted (") +
                           (signal == SIGINT    ? "SIGINT"
                            : signal == SIGTERM ? "SIGTERM"
                                                : "a signal") +
                           ")");
  }
}

}  // namespace retrotrack
