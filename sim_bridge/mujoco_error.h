#pragma once

#include <stdexcept>
#include <string>

namespace tevir::sim {

/// A MuJoCo error (mju_error) turned into an exception instead of an exit of the process.
class MujocoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Installs MuJoCo's error and warning hooks, once per process (idempotent, thread-safe):
/// mju_error throws MujocoError; mju_warning is logged and counted.
void InstallMujocoHooks();

/// Number of MuJoCo warnings since the process started (tests fail on any).
int MujocoWarningCount();
/// The text of the last MuJoCo warning ("" if none).
std::string LastMujocoWarning();

}  // namespace tevir::sim
