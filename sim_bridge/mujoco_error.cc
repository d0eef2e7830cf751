#include "sim_bridge/mujoco_error.h"

#include <mujoco/mujoco.h>

#include <atomic>
#include <mutex>

namespace tevir::sim {
namespace {

std::atomic<int> g_warnings{0};
std::mutex g_mutex;
std::string g_last_warning;

void OnError(const char* message) { throw MujocoError(std::string("MuJoCo error: ") + message); }

void OnWarning(const char* message) {
  ++g_warnings;
  std::lock_guard<std::mutex> lock(g_mutex);
  g_last_warning = message;
}

}  // namespace

void InstallMujocoHooks() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = OnError;
    mju_user_warning = OnWarning;
  });
}

int MujocoWarningCount() { return g_warnings; }

std::string LastMujocoWarning() {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_last_warning;
}

}  // namespace tevir::sim
