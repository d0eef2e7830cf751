#include "idl/dds_error.h"

#include <dds/dds.h>

namespace tevir::dds {

DdsError::DdsError(const std::string& call, int return_code)
    : std::runtime_error(call + " failed: " + dds_strretcode(return_code)),
      return_code_(return_code) {}

int CheckReturn(int rc, const char* call) {
  if (rc < 0) throw DdsError(call, rc);
  return rc;
}

}  // namespace tevir::dds
