#include "idl/dds_error.h"

#include <dds/dds.h>

namespace tevir::dds {

DdsError::DdsError(const std::string& call, int return_code)
    : std::runtime_error(call + " failed: " + dds_strretcode(return_code)),
      return_code_(return_code) {}

bool DdsError::timed_out() const { return return_code_ == DDS_RETCODE_TIMEOUT; }

int CheckReturn(int rc, const char* call) {
  if (rc < 0) throw DdsError(call, rc);
  return rc;
}

void RetryOnTimeout(const std::function<void()>& write, int attempts,
                    const std::function<bool()>& keep_trying) {
  for (int attempt = 1;; ++attempt) {
    try {
      write();
      return;
    } catch (const DdsError& e) {
      const bool more = attempts > 0 ? attempt < attempts : (keep_trying && keep_trying());
      if (!e.timed_out() || !more) throw;
    }
  }
}

}  // namespace tevir::dds
