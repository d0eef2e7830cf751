#pragma once

#include <stdexcept>
#include <string>

namespace tevir::dds {

/// A Cyclone DDS call failed. what() names the call and Cyclone's return-code text.
class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& call, int return_code);
  int return_code() const { return return_code_; }

 private:
  int return_code_;
};

/// Throws DdsError when `rc` (a dds_return_t or dds_entity_t) is negative; returns it otherwise.
/// The one place where Cyclone's error codes become C++ errors.
int CheckReturn(int rc, const char* call);

}  // namespace tevir::dds

/// Evaluates a Cyclone DDS call and throws tevir::dds::DdsError if it returned an error.
#define TEVIR_DDS_CHECK(call) ::tevir::dds::CheckReturn((call), #call)
