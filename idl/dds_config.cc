#include "idl/dds_config.h"

#include <unistd.h>

#include <sstream>

#include "base/check.h"

namespace tevir::dds {

std::string DdsConfig::ToXml() const {
  std::ostringstream xml;
  xml << "<CycloneDDS><Domain Id=\"any\">";
  // Multicast is forced on `lo` (Linux does not flag it multicast-capable); with it, discovery
  // across processes works without the participant-index limit (reference/dds-and-bags.md).
  xml << "<General><Interfaces><NetworkInterface "
      << (interface.find_first_not_of("0123456789.") == std::string::npos ? "address" : "name")
      << "=\"" << interface << "\"" << (interface == "lo" ? " multicast=\"true\"" : "")
      << "/></Interfaces>"
      // Whole 64x64 RGB observations fit in one message; fewer fragments, fewer retransmits.
      << "<MaxMessageSize>65500B</MaxMessageSize></General>";
  xml << "<Discovery><MaxAutoParticipantIndex>" << max_participant_index
      << "</MaxAutoParticipantIndex>";
  if (!tag.empty()) xml << "<Tag>" << tag << "</Tag>";
  xml << "</Discovery>";
  // Request large socket buffers but accept what the kernel grants ("max", not "min").
  xml << "<Internal><SocketReceiveBufferSize max=\"16MiB\"/>"
      << "<SocketSendBufferSize max=\"8MiB\"/>"
      << "<Watermarks><WhcHigh>4MiB</WhcHigh></Watermarks></Internal>";
  xml << "<SharedMemory><Enable>false</Enable></SharedMemory>";
  xml << "<Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>";
  xml << extra_xml;
  xml << "</Domain></CycloneDDS>";
  return xml.str();
}

std::string DdsConfig::EnclaveDir() const {
  if (keystore.empty() && enclave.empty()) return "";
  TEVIR_THROW_UNLESS(!keystore.empty() && !enclave.empty(),
                     "DDS security needs both a keystore and an enclave (got keystore '", keystore,
                     "', enclave '", enclave, "')");
  return keystore + "/enclaves/" + enclave;
}

DdsConfig TestConfig(uint32_t domain_id) {
  DdsConfig config;
  config.domain_id = domain_id;
  config.tag = "tevir-test-" + std::to_string(::getpid());
  return config;
}

}  // namespace tevir::dds
