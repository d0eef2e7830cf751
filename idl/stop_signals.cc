#include "idl/stop_signals.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace tevir {
namespace {

int g_pipe[2] = {-1, -1};

void OnSignal(int sig) {
  const int saved_errno = errno;
  const unsigned char byte = static_cast<unsigned char>(sig);
  [[maybe_unused]] const ssize_t n = write(g_pipe[1], &byte, 1);
  errno = saved_errno;
}

void Install(void (*handler)(int)) {
  struct sigaction action {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace

StopSignals::StopSignals(std::function<void()> stop) {
  if (pipe(g_pipe) != 0) throw std::runtime_error("cannot create the signal pipe");
  Install(OnSignal);
  thread_ = std::thread([stop = std::move(stop)] {
    int signals = 0;
    for (;;) {
      unsigned char sig = 0;
      const ssize_t n = read(g_pipe[0], &sig, 1);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0 || sig == 0) return;  // byte 0: the owner is done
      if (++signals == 1) {
        std::fprintf(stderr, "signal %d received: stopping (again to exit at once)\n", sig);
        stop();
      } else {
        std::fprintf(stderr, "second signal: exiting now\n");
        std::_Exit(1);
      }
    }
  });
}

StopSignals::~StopSignals() {
  Install(SIG_DFL);
  const unsigned char done = 0;
  [[maybe_unused]] const ssize_t n = write(g_pipe[1], &done, 1);
  thread_.join();
  close(g_pipe[0]);
  close(g_pipe[1]);
  g_pipe[0] = g_pipe[1] = -1;
}

}  // namespace tevir
