// Fuzz target: bag files as tevir-bag opens them: MCAP (every record and chunk, the messages),
// a SQLite file as rosbag2's sqlite3 storage and as tevir's own bag.

#include <cstdint>
#include <vector>

#include "clients/bag/bag_file.h"
#include "clients/bag/rosbag2/mcap.h"
#include "clients/bag/rosbag2/sqlite3_storage.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tevir::bag;
  if (size < 1) return 0;
  try {
    if (data[0] % 2 == 0) {
      rosbag2::McapReader reader(tevir::fuzz::WriteInput(data + 1, size - 1, ".mcap"));
      reader.Scan();
      rosbag2::McapReader::Cursor cursor = reader.Messages({});
      rosbag2::McapMessage m;
      for (int n = 0; n < 100000 && cursor.Next(&m); ++n) {
      }
    } else {
      const std::string path = tevir::fuzz::WriteInput(data + 1, size - 1, ".db3");
      try {
        rosbag2::Sqlite3Reader reader(path);
        reader.MessageCounts();
        auto cursor = reader.Messages({});
        rosbag2::Sqlite3Message m;
        for (int n = 0; n < 100000 && cursor.Next(&m); ++n) {
        }
      } catch (const BagError&) {
      }
      BagReader bag(path);
      bag.Summary();
      bag.ForEach({}, 0, [](const BagMessage&) { return true; });
    }
  } catch (const BagError&) {
  }
  return 0;
}
