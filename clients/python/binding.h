#pragma once

// What the parts of the Python module `_tevir` share (docs/python.md).

#include <pybind11/pybind11.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "clients/reward_client.h"
#include "idl/dds.h"
#include "idl/messages.h"

namespace tevir::python {

/// A timeout in seconds from Python; throws InvalidArgument outside [0, 1e7).
std::chrono::milliseconds Ms(double seconds);

/// The DDS configuration of a participant from the constructor arguments every client takes.
dds::DdsConfig ConfigOf(uint32_t domain, const std::string& tag, const std::string& interface,
                        const std::string& keystore, const std::string& enclave,
                        const std::string& topic_prefix);

/// Waits (without the GIL) for a server's heartbeat and returns it as a dict; throws
/// clients::TimeoutError.
pybind11::dict WaitForServer(clients::RewardClient& client, double timeout_s);

/// One step's Reward as Python sees it.
struct Reward {
  uint64_t episode = 0;
  uint32_t step = 0;
  double total = 0, dist = 0, prog = 0, expl = 0;
  uint32_t m = 0, h_star = 0;
  bool used_sparse = false;
  std::string status = "OK";
};
Reward FromMsg(const msg::Reward& r);

/// Adds SimClient (sim_binding.cc).
void BindSim(pybind11::module_& m);

}  // namespace tevir::python
