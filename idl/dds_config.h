#pragma once

#include <cstdint>
#include <string>

namespace tevir::dds {

/// How a process joins DDS. The defaults are loopback-only: nothing leaves the machine unless
/// `interface` is changed, so tests and local runs never touch the default network interface.
struct DdsConfig {
  /// DDS domain id (roughly 0..232 with the default port map).
  uint32_t domain_id = 0;
  /// Network interface name or address Cyclone binds to ("lo" for loopback only).
  std::string interface = "lo";
  /// Discovery tag: participants only match peers with the same tag (test isolation).
  std::string tag;
  /// Prefix of every topic name ("tevir/" gives "tevir/observation", ...).
  std::string topic_prefix = "tevir/";
  /// Highest automatic participant index (processes per domain per host - 1).
  int max_participant_index = 64;
  /// Extra Cyclone XML fragments appended to the generated configuration.
  std::string extra_xml;
  /// DDS Security (docs/security.md): a keystore made by scripts/make-keystore, and the name of
  /// this process's enclave in it (its identity and permissions). Both empty: no security.
  std::string keystore;
  std::string enclave;

  /// keystore/enclaves/enclave; empty without security. Throws InvalidArgument when only one
  /// of the two is set.
  std::string EnclaveDir() const;

  /// The Cyclone configuration XML this config stands for.
  std::string ToXml() const;
};

/// A config for a test: loopback, the given domain, and a tag unique to this process, so
/// test processes running at the same time never see each other.
DdsConfig TestConfig(uint32_t domain_id = 0);

}  // namespace tevir::dds
