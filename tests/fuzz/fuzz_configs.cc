// Fuzz target: the YAML texts tevir reads from outside: the cell config, the server config
// (through a file), the RL worker's config (through a file), rosbag2's metadata.yaml and
// offered_qos_profiles strings. The first byte picks the parser.

#include <cstdint>
#include <string>

#include <yaml-cpp/yaml.h>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "clients/bag/rosbag2/rosbag2_metadata.h"
#include "clients/cell/cell_config.h"
#include "clients/rl/rl_config.h"
#include "reward_server/service/server_config.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tevir;
  if (size < 1) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    switch (data[0] % 5) {
      case 0: cell::ParseCellConfig(text); break;
      case 1: bag::rosbag2::ParseMetadata(text, "fuzz"); break;
      case 2: bag::rosbag2::ParseQosProfiles(text); break;
      case 3: LoadServerConfig(fuzz::WriteInput(data + 1, size - 1, "-server.yaml")); break;
      case 4: rl::LoadRlConfig(fuzz::WriteInput(data + 1, size - 1, "-rl.yaml")); break;
    }
  } catch (const InvalidArgument&) {
  } catch (const bag::BagError&) {
  } catch (const YAML::Exception&) {
  }
  return 0;
}
