#pragma once

#include <functional>
#include <stdexcept>
#include <string>

namespace tevir::dds {

/// A Cyclone DDS call failed. what() names the call and Cyclone's return-code text.
class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& call, int return_code);
  int return_code() const { return return_code_; }
  /// DDS_RETCODE_TIMEOUT: a reliable write waited its max-blocking time for readers that did
  /// not acknowledge (full, overloaded, or a peer that died and whose lease has not run out).
  bool timed_out() const;

 private:
  int return_code_;
};

/// Throws DdsError when `rc` (a dds_return_t or dds_entity_t) is negative; returns it otherwise.
/// The one place where Cyclone's error codes become C++ errors.
int CheckReturn(int rc, const char* call);

/// Calls `write` again while it throws a DdsError with DDS_RETCODE_TIMEOUT (a reliable write
/// waits at most its max-blocking time for a full reader): at most `attempts` calls in all,
/// or, with attempts = 0, for as long as `keep_trying()` holds. Any other error, and the last
/// timeout, is rethrown.
void RetryOnTimeout(const std::function<void()>& write, int attempts,
                    const std::function<bool()>& keep_trying = {});

}  // namespace tevir::dds

/// Evaluates a Cyclone DDS call and throws tevir::dds::DdsError if it returned an error.
#define TEVIR_DDS_CHECK(call) ::tevir::dds::CheckReturn((call), #call)
