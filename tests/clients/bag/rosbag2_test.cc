// rosbag2 folders: metadata.yaml, the sqlite3 storage (files laid out with raw SQL as rosbag2
// writes them), MCAP (files written byte by byte from the spec, and round trips), the folder
// reader and writer, and `tevir-bag info`.

#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "clients/bag/bag_file.h"
#include "clients/bag/rosbag2/crc32.h"
#include "clients/bag/rosbag2/mcap.h"
#include "clients/bag/rosbag2/rosbag2_bag.h"
#include "clients/bag/rosbag2/rosbag2_info.h"
#include "clients/bag/rosbag2/rosbag2_metadata.h"
#include "clients/bag/rosbag2/sqlite3_storage.h"

namespace tevir::bag::rosbag2 {
namespace {

namespace fs = std::filesystem;

// The message of a BagError thrown by `f`, or "no error".
template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const BagError& e) {
    return e.what();
  }
  return "no error";
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// A CDR-looking payload: the 4-byte little-endian encapsulation header and `n` bytes from `seed`.
std::vector<uint8_t> Payload(int seed, size_t n = 8) {
  std::vector<uint8_t> p = {0x00, 0x01, 0x00, 0x00};
  for (size_t i = 0; i < n; ++i) p.push_back(static_cast<uint8_t>(seed * 31 + static_cast<int>(i)));
  return p;
}

class Rosbag2Test : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tevir_rosbag2_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// ---------------------------------------------------------------------------------------------
// CRC-32

// zlib's check values.
// Found by fuzz_bag_files: a chunk whose uncompressed_size says 4 GiB was allocated before it
// was decompressed. The size is now checked first.
TEST(McapTest, AChunkClaimingAHugeSizeIsRefusedBeforeAllocating) {
  try {
    McapReader reader(TEVIR_TEST_DATA "/mcap_chunk_bomb.mcap");
    reader.Scan();
    McapReader::Cursor cursor = reader.Messages({});
    McapMessage m;
    while (cursor.Next(&m)) {
    }
    ADD_FAILURE() << "the bomb was read";
  } catch (const BagError& e) {
    EXPECT_NE(std::string(e.what()).find("says uncompressed_size 4294967296"), std::string::npos)
        << e.what();
  }
}

TEST(Crc32Test, MatchesZlibCheckValues) {
  EXPECT_EQ(ComputeCrc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(ComputeCrc32("", 0), 0u);
  EXPECT_EQ(ComputeCrc32("a", 1), 0xE8B7BE43u);
  const std::string fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(ComputeCrc32(fox.data(), fox.size()), 0x414FA339u);
}

// Eight bytes at a time, fed in pieces, equals the bit-by-bit definition.
TEST(Crc32Test, PiecesAgreeWithTheBitwiseDefinition) {
  std::mt19937 rng(7);
  std::vector<uint8_t> data(1000);
  for (uint8_t& b : data) b = static_cast<uint8_t>(rng());
  uint32_t bitwise = 0xFFFFFFFFu;
  for (const uint8_t b : data) {
    bitwise ^= b;
    for (int k = 0; k < 8; ++k)
      bitwise = (bitwise & 1u) ? 0xEDB88320u ^ (bitwise >> 1) : bitwise >> 1;
  }
  bitwise = ~bitwise;
  Crc32 crc;
  for (size_t pos = 0; pos < data.size();) {
    const size_t n = std::min<size_t>(rng() % 23, data.size() - pos);
    crc.Update(data.data() + pos, n);
    pos += n;
  }
  EXPECT_EQ(crc.value(), bitwise);
  EXPECT_EQ(ComputeCrc32(data.data(), data.size()), bitwise);
}

// ---------------------------------------------------------------------------------------------
// QoS and metadata.yaml

// Humble's form of a recorded profile (discovery: history 3, depth 0), and two publishers.
constexpr const char* kIntQos =
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: "
    "9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  "
    "liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  "
    "avoid_ros_namespace_conventions: false\n- history: 1\n  depth: 5\n  reliability: 2\n  "
    "durability: 1\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n"
    "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  "
    "avoid_ros_namespace_conventions: false";

// Jazzy's form (names).
constexpr const char* kNamedQos =
    "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n  "
    "deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    "
    "nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: "
    "9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";

// Integer enums (metadata v8 and older) with the discovery profile history 3, depth 0.
TEST(QosTest, ParsesIntegerEnums) {
  const auto q = ParseQosProfiles(kIntQos);
  ASSERT_EQ(q.size(), 2u);
  EXPECT_EQ(q[0].history, History::kUnknown);
  EXPECT_EQ(q[0].depth, 0);
  EXPECT_EQ(q[0].reliability, Reliability::kReliable);
  EXPECT_EQ(q[0].durability, Durability::kVolatile);
  EXPECT_EQ(q[1].history, History::kKeepLast);
  EXPECT_EQ(q[1].depth, 5);
  EXPECT_EQ(q[1].reliability, Reliability::kBestEffort);
  EXPECT_EQ(q[1].durability, Durability::kTransientLocal);
  EXPECT_EQ(QosSummary(q[0]), "reliable/volatile/unknown");
  EXPECT_EQ(QosSummary(q[1]), "best_effort/transient_local/keep_last 5");
}

// Names (metadata v9), keep_all and system_default included.
TEST(QosTest, ParsesNames) {
  const auto q = ParseQosProfiles(kNamedQos);
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(QosSummary(q[0]), "reliable/volatile/keep_last 10");
  const auto all = ParseQosProfiles(
      "- history: keep_all\n  reliability: best_effort\n  durability: transient_local\n"
      "- history: system_default\n  depth: 0\n  reliability: system_default\n  durability: "
      "system_default\n");
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(QosSummary(all[0]), "best_effort/transient_local/keep_all");
  EXPECT_EQ(all[1].history, History::kSystemDefault);
  EXPECT_EQ(all[1].reliability, Reliability::kSystemDefault);
}

// An empty string is no profile; values outside the enums and non-sequences are refused.
TEST(QosTest, EmptyIsNoneAndBadValuesAreRefused) {
  EXPECT_TRUE(ParseQosProfiles("").empty());
  EXPECT_TRUE(ParseQosProfiles("  \n").empty());
  EXPECT_TRUE(Contains(ErrorOf([] {
                         ParseQosProfiles(
                             "- history: 1\n  depth: 1\n  reliability: "
                             "7\n  durability: 1\n");
                       }),
                       "'reliability' has an unknown value '7'"));
  EXPECT_TRUE(Contains(ErrorOf([] { ParseQosProfiles("history: 1"); }), "not a YAML sequence"));
  EXPECT_TRUE(Contains(ErrorOf([] {
                         ParseQosProfiles(
                             "- history: keep_last\n  reliability: "
                             "reliable\n  durability: volatile\n");
                       }),
                       "no 'depth'"));
}

// What QosProfilesYaml writes parses back, as integers below v9 and as names from v9.
TEST(QosTest, WritesBothFormsReadably) {
  const std::vector<QosProfile> q = {
      {Reliability::kReliable, Durability::kTransientLocal, History::kKeepLast, 7},
      {Reliability::kBestEffort, Durability::kVolatile, History::kKeepAll, 0}};
  const std::string v5 = QosProfilesYaml(q, 5);
  const std::string v9 = QosProfilesYaml(q, 9);
  EXPECT_TRUE(Contains(v5, "reliability: 1")) << v5;
  EXPECT_TRUE(Contains(v9, "reliability: reliable")) << v9;
  EXPECT_TRUE(Contains(v9, "liveliness: automatic")) << v9;
  EXPECT_EQ(ParseQosProfiles(v5), q);
  EXPECT_EQ(ParseQosProfiles(v9), q);
  EXPECT_EQ(QosProfilesYaml({}, 9), "");
}

// metadata.yaml as the distros write it: Foxy 4 (no files), Humble 5, Iron 7 (hash,
// custom_data), 8 (ros_distro), Jazzy 9 (QoS names).
std::string MetadataText(int version) {
  const bool names = version >= 9;
  std::string qos = names ? kNamedQos : kIntQos;
  // Inside a YAML double-quoted string.
  std::string quoted;
  for (const char c : qos) quoted += c == '\n' ? std::string("\\n") : std::string(1, c);
  std::string y = "rosbag2_bagfile_information:\n  version: " + std::to_string(version) +
                  "\n  storage_identifier: " + (version >= 7 ? "mcap" : "sqlite3") +
                  "\n  duration:\n    nanoseconds: 2500000000\n  starting_time:\n"
                  "    nanoseconds_since_epoch: 1700000000123456789\n  message_count: 7\n"
                  "  topics_with_message_count:\n"
                  "    - topic_metadata:\n        name: /cam/image_raw\n"
                  "        type: sensor_msgs/msg/Image\n        serialization_format: cdr\n"
                  "        offered_qos_profiles: \"" +
                  quoted + "\"\n";
  if (version >= 7) y += "        type_description_hash: RIHS01_abc\n";
  y += "      message_count: 5\n    - topic_metadata:\n        name: /empty_qos\n"
       "        type: std_msgs/msg/String\n        serialization_format: cdr\n"
       "        offered_qos_profiles: \"\"\n";
  if (version >= 7) y += "        type_description_hash: \"\"\n";
  y += "      message_count: 2\n  compression_format: \"\"\n  compression_mode: \"\"\n"
       "  relative_file_paths:\n    - bag_0.db3\n";
  if (version >= 5) {
    y += "  files:\n    - path: bag_0.db3\n      starting_time:\n"
         "        nanoseconds_since_epoch: 1700000000123456789\n      duration:\n"
         "        nanoseconds: 2500000000\n      message_count: 7\n";
  }
  if (version >= 6) y += version >= 7 ? "  custom_data:\n    robot: r2\n" : "  custom_data: ~\n";
  if (version >= 8) y += "  ros_distro: " + std::string(names ? "jazzy" : "iron") + "\n";
  return y;
}

// Versions 4, 5, 7, 8 and 9 parse with their fields and QoS (both forms, empty).
TEST(MetadataTest, ParsesVersions4To9) {
  for (const int version : {4, 5, 7, 8, 9}) {
    SCOPED_TRACE("version " + std::to_string(version));
    const BagMetadata m = ParseMetadata(MetadataText(version), "metadata.yaml");
    EXPECT_EQ(m.version, version);
    EXPECT_EQ(m.storage_identifier, version >= 7 ? "mcap" : "sqlite3");
    EXPECT_EQ(m.duration_ns, 2500000000);
    EXPECT_EQ(m.starting_time_ns, 1700000000123456789);
    EXPECT_EQ(m.message_count, 7u);
    ASSERT_EQ(m.topics.size(), 2u);
    EXPECT_EQ(m.topics[0].topic.name, "/cam/image_raw");
    EXPECT_EQ(m.topics[0].topic.type, "sensor_msgs/msg/Image");
    EXPECT_EQ(m.topics[0].topic.serialization_format, "cdr");
    EXPECT_EQ(m.topics[0].message_count, 5u);
    ASSERT_EQ(m.topics[0].topic.qos.size(), version >= 9 ? 1u : 2u);
    EXPECT_EQ(QosSummary(m.topics[0].topic.qos[0]),
              version >= 9 ? "reliable/volatile/keep_last 10" : "reliable/volatile/unknown");
    EXPECT_TRUE(m.topics[1].topic.qos.empty());
    EXPECT_EQ(m.topics[0].topic.type_description_hash, version >= 7 ? "RIHS01_abc" : "");
    EXPECT_EQ(m.relative_file_paths, std::vector<std::string>{"bag_0.db3"});
    EXPECT_EQ(m.files.size(), version >= 5 ? 1u : 0u);
    if (version >= 5) {
      EXPECT_EQ(m.files[0].path, "bag_0.db3");
      EXPECT_EQ(m.files[0].message_count, 7u);
      EXPECT_EQ(m.files[0].duration_ns, 2500000000);
    }
    EXPECT_EQ(m.custom_data.size(), version >= 7 ? 1u : 0u);
    EXPECT_EQ(m.ros_distro, version >= 9 ? "jazzy" : version >= 8 ? "iron" : "");
  }
}

// Versions 3 and 10 are refused, saying which versions are read; a missing field is named.
TEST(MetadataTest, RefusesOtherVersionsAndMissingFields) {
  for (const int version : {3, 10}) {
    std::string text = MetadataText(5);
    text.replace(text.find("version: 5"), 10, "version: " + std::to_string(version));
    const std::string error = ErrorOf([&] { ParseMetadata(text, "m.yaml"); });
    EXPECT_TRUE(Contains(error, "metadata version " + std::to_string(version) +
                                    " is not supported (this reader takes versions 4 to 9)"))
        << error;
  }
  std::string text = MetadataText(5);
  text.erase(text.find("  message_count: 7\n"), 19);
  EXPECT_TRUE(Contains(ErrorOf([&] { ParseMetadata(text, "m.yaml"); }), "no 'message_count'"));
  EXPECT_TRUE(Contains(ErrorOf([] { ParseMetadata("other: 1\n", "m.yaml"); }),
                       "no rosbag2_bagfile_information"));
}

// What the writer emits for each version parses back to the same metadata.
TEST(MetadataTest, WrittenMetadataParsesBack) {
  for (int version = kMinMetadataVersion; version <= kMaxMetadataVersion; ++version) {
    SCOPED_TRACE("version " + std::to_string(version));
    BagMetadata m = ParseMetadata(MetadataText(std::max(version, 5)), "in");
    m.version = version;
    if (version < 5) m.files.clear();
    if (version < 6) m.custom_data.clear();
    if (version < 7) {
      for (auto& t : m.topics) t.topic.type_description_hash.clear();
    }
    if (version < 8) m.ros_distro.clear();
    const std::string text = MetadataFileYaml(m);
    const BagMetadata back = ParseMetadata(text, "out");
    EXPECT_EQ(back.version, version);
    EXPECT_EQ(back.message_count, m.message_count);
    EXPECT_EQ(back.starting_time_ns, m.starting_time_ns);
    ASSERT_EQ(back.topics.size(), m.topics.size());
    EXPECT_EQ(back.topics[0].topic.qos, m.topics[0].topic.qos);
    EXPECT_EQ(back.topics[0].topic.type_description_hash, m.topics[0].topic.type_description_hash);
    EXPECT_EQ(back.files.size(), m.files.size());
    EXPECT_EQ(back.custom_data, m.custom_data);
    EXPECT_EQ(back.ros_distro, m.ros_distro);
    EXPECT_EQ(Contains(text, "reliability: reliable"), version >= 9) << text;
  }
}

// ---------------------------------------------------------------------------------------------
// sqlite3 storage, files laid out with raw SQL as rosbag2 writes each schema version

void Exec(sqlite3* db, const std::string& sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error != nullptr ? error : "";
  sqlite3_free(error);
  ASSERT_EQ(rc, SQLITE_OK) << sql << ": " << message;
}

// A .db3 file of `schema` 1 to 4 with two topics and four messages (times 300, 100, 200, 200).
void MakeRosbag2Db(const std::string& path, int schema,
                   const std::vector<std::pair<int64_t, int64_t>>& messages = {
                       {1, 300}, {2, 100}, {1, 200}, {2, 200}}) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const std::string qos_column = schema >= 2 ? ",offered_qos_profiles TEXT NOT NULL" : "";
  const std::string hash_column = schema >= 4 ? ",type_description_hash TEXT NOT NULL" : "";
  if (schema >= 3) {
    Exec(db, "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL)");
    Exec(db,
         "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,"
         "metadata TEXT NOT NULL)");
  }
  Exec(db,
       "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
       "serialization_format TEXT NOT NULL" +
           qos_column + hash_column + ")");
  if (schema >= 4) {
    Exec(db,
         "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY,topic_type TEXT NOT NULL,"
         "encoding TEXT NOT NULL,encoded_message_definition TEXT NOT NULL,"
         "type_description_hash TEXT NOT NULL)");
  }
  Exec(db,
       "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
       "timestamp INTEGER NOT NULL, data BLOB NOT NULL)");
  Exec(db, "CREATE INDEX timestamp_idx ON messages (timestamp ASC)");
  if (schema >= 3) {
    Exec(db, "INSERT INTO schema VALUES (" + std::to_string(schema) + ", '" +
                 (schema >= 4 ? "jazzy" : "humble") + "')");
    Exec(db, "INSERT INTO metadata (metadata_version, metadata) VALUES (" +
                 std::string(schema >= 4 ? "9" : "5") + ", 'version: 5')");
  }
  // Topics with the QoS form of the distro.
  const std::string qos = schema >= 4 ? kNamedQos : kIntQos;
  sqlite3_stmt* s = nullptr;
  std::string insert = "INSERT INTO topics VALUES (?, ?, ?, 'cdr'";
  insert += schema >= 2 ? ", ?" : "";
  insert += schema >= 4 ? ", ?" : "";
  insert += ")";
  ASSERT_EQ(sqlite3_prepare_v2(db, insert.c_str(), -1, &s, nullptr), SQLITE_OK);
  const char* names[] = {"/cam/image_raw", "/joint_states"};
  const char* types[] = {"sensor_msgs/msg/Image", "sensor_msgs/msg/JointState"};
  for (int i = 0; i < 2; ++i) {
    sqlite3_bind_int(s, 1, i + 1);
    sqlite3_bind_text(s, 2, names[i], -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 3, types[i], -1, SQLITE_TRANSIENT);
    if (schema >= 2) sqlite3_bind_text(s, 4, i == 0 ? qos.c_str() : "", -1, SQLITE_TRANSIENT);
    if (schema >= 4) sqlite3_bind_text(s, 5, i == 0 ? "RIHS01_img" : "", -1, SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
    sqlite3_reset(s);
  }
  sqlite3_finalize(s);
  if (schema >= 4) {
    Exec(db,
         "INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
         "type_description_hash) VALUES ('sensor_msgs/msg/Image', 'ros2msg', 'uint32 height', "
         "'RIHS01_img')");
  }
  ASSERT_EQ(
      sqlite3_prepare_v2(db, "INSERT INTO messages (timestamp, topic_id, data) VALUES (?, ?, ?)",
                         -1, &s, nullptr),
      SQLITE_OK);
  Exec(db, "BEGIN");
  int n = 0;
  for (const auto& [topic, time] : messages) {
    const std::vector<uint8_t> data = Payload(n++, 16);
    sqlite3_bind_int64(s, 1, time);
    sqlite3_bind_int64(s, 2, topic);
    sqlite3_bind_blob(s, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
    sqlite3_reset(s);
  }
  Exec(db, "COMMIT");
  sqlite3_finalize(s);
  sqlite3_close(db);
}

// Schemas 1 to 4: version, distro, topics with QoS and hashes, definitions, and messages in
// timestamp order with the id breaking ties, all or one topic.
TEST_F(Rosbag2Test, Sqlite3ReadsSchemas1To4) {
  for (int schema = 1; schema <= 4; ++schema) {
    SCOPED_TRACE("schema " + std::to_string(schema));
    const std::string path = Path("s" + std::to_string(schema) + ".db3");
    MakeRosbag2Db(path, schema);
    const Sqlite3Reader r(path);
    EXPECT_EQ(r.schema_version(), schema);
    EXPECT_EQ(r.ros_distro(), schema == 4 ? "jazzy" : schema == 3 ? "humble" : "");
    EXPECT_EQ(r.metadata_version(), schema == 4 ? 9 : schema == 3 ? 5 : 0);
    ASSERT_EQ(r.topics().size(), 2u);
    EXPECT_EQ(r.topics()[0].name, "/cam/image_raw");
    EXPECT_EQ(r.topics()[1].type, "sensor_msgs/msg/JointState");
    EXPECT_EQ(r.topics()[0].serialization_format, "cdr");
    const auto qos = ParseQosProfiles(r.topics()[0].offered_qos_profiles);
    if (schema == 1) {
      EXPECT_TRUE(qos.empty());
    } else {
      ASSERT_FALSE(qos.empty());
      EXPECT_EQ(qos[0].reliability, Reliability::kReliable);
      EXPECT_EQ(qos[0].durability, Durability::kVolatile);
    }
    EXPECT_EQ(r.topics()[0].type_description_hash, schema == 4 ? "RIHS01_img" : "");
    ASSERT_EQ(r.message_definitions().size(), schema == 4 ? 1u : 0u);
    if (schema == 4) {
      EXPECT_EQ(r.message_definitions()[0].encoded_message_definition, "uint32 height");
    }
    std::vector<int64_t> ids;
    std::vector<int64_t> times;
    r.ForEach({}, [&](const Sqlite3Message& m) {
      ids.push_back(m.id);
      times.push_back(m.timestamp_ns);
      EXPECT_EQ(m.data, Payload(static_cast<int>(m.id - 1), 16));
      return true;
    });
    EXPECT_EQ(ids, (std::vector<int64_t>{2, 3, 4, 1}));
    EXPECT_EQ(times, (std::vector<int64_t>{100, 200, 200, 300}));
    ids.clear();
    r.ForEach({2}, [&](const Sqlite3Message& m) {
      ids.push_back(m.id);
      return true;
    });
    EXPECT_EQ(ids, (std::vector<int64_t>{2, 4}));
    EXPECT_EQ(r.MessageCounts(), (std::map<int64_t, uint64_t>{{1, 2}, {2, 2}}));
    EXPECT_EQ(r.TimeRange(), (std::pair<int64_t, int64_t>{100, 300}));
    EXPECT_NO_THROW(r.CheckIntegrity());
  }
}

// Not SQLite, SQLite without the tables, truncated and damaged files are refused clearly.
TEST_F(Rosbag2Test, Sqlite3RefusesBadFiles) {
  const std::string text = Path("notes.db3");
  std::ofstream(text) << "not a database at all, just some text\n";
  EXPECT_TRUE(Contains(ErrorOf([&] { Sqlite3Reader r(text); }), "not a SQLite database"));

  const std::string other = Path("other.db3");
  sqlite3* db = nullptr;
  sqlite3_open(other.c_str(), &db);
  Exec(db, "CREATE TABLE t(x INTEGER); INSERT INTO t VALUES (1);");
  sqlite3_close(db);
  EXPECT_TRUE(Contains(ErrorOf([&] { Sqlite3Reader r(other); }), "no table topics"));

  // A bag of many pages, cut in half.
  std::vector<std::pair<int64_t, int64_t>> many;
  for (int i = 0; i < 3000; ++i) many.emplace_back(1 + i % 2, i);
  const std::string full = Path("full.db3");
  MakeRosbag2Db(full, 3, many);
  std::vector<uint8_t> bytes = ReadBytes(full);
  ASSERT_GT(bytes.size(), 40000u);
  const std::string cut = Path("cut.db3");
  WriteBytes(cut, std::vector<uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  EXPECT_TRUE(Contains(ErrorOf([&] { Sqlite3Reader r(cut); }), "is truncated"))
      << ErrorOf([&] { Sqlite3Reader r(cut); });

  // Garbage over the pages after the first two: reading or the integrity check says damaged.
  const std::string damaged = Path("damaged.db3");
  for (size_t i = 8192; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(i * 7 + 13);
  WriteBytes(damaged, bytes);
  const std::string error = ErrorOf([&] {
    Sqlite3Reader r(damaged);
    r.CheckIntegrity();
    r.ForEach({}, [](const Sqlite3Message&) { return true; });
  });
  EXPECT_TRUE(Contains(error, "damaged") || Contains(error, "malformed")) << error;
}

// The writer lays the file out as Humble does (schema 3) and the reader takes it back.
TEST_F(Rosbag2Test, Sqlite3WriterWritesHumblesSchema3) {
  const std::string path = Path("w.db3");
  {
    Sqlite3Writer w(path, "humble");
    const int64_t t = w.AddTopic({0, "/a", "std_msgs/msg/String", "cdr", "", ""});
    const std::vector<uint8_t> empty;
    const std::vector<uint8_t> data = Payload(1);
    w.Write(t, 20, data.data(), data.size());
    w.Write(t, 10, empty.data(), 0);
    w.SetMetadata(5, "version: 5\n");
    w.Close();
  }
  EXPECT_THROW(Sqlite3Writer(path, "humble"), BagError);
  EXPECT_FALSE(fs::exists(path + "-wal"));
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  const auto scalar = [&](const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
    std::string out;
    if (sqlite3_step(s) == SQLITE_ROW)
      out = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    sqlite3_finalize(s);
    return out;
  };
  EXPECT_EQ(scalar("SELECT schema_version || ' ' || ros_distro FROM schema"), "3 humble");
  EXPECT_EQ(scalar("SELECT metadata_version FROM metadata"), "5");
  EXPECT_EQ(scalar("SELECT name FROM sqlite_master WHERE type = 'index'"), "timestamp_idx");
  EXPECT_EQ(scalar("SELECT COUNT(*) FROM pragma_table_info('topics')"), "5");
  EXPECT_EQ(scalar("PRAGMA journal_mode"), "delete");
  sqlite3_close(db);
  const Sqlite3Reader r(path);
  EXPECT_EQ(r.schema_version(), 3);
  std::vector<size_t> sizes;
  r.ForEach({}, [&](const Sqlite3Message& m) {
    sizes.push_back(m.data.size());
    return true;
  });
  EXPECT_EQ(sizes, (std::vector<size_t>{0, 12}));
}

// ---------------------------------------------------------------------------------------------
// MCAP, written byte by byte from the spec

struct Bytes {
  std::vector<uint8_t> v;
  Bytes& U8(uint8_t x) {
    v.push_back(x);
    return *this;
  }
  Bytes& Le(uint64_t x, int n) {
    for (int i = 0; i < n; ++i) v.push_back(static_cast<uint8_t>(x >> (8 * i)));
    return *this;
  }
  Bytes& U16(uint16_t x) { return Le(x, 2); }
  Bytes& U32(uint32_t x) { return Le(x, 4); }
  Bytes& U64(uint64_t x) { return Le(x, 8); }
  Bytes& Str(const std::string& s) {
    U32(static_cast<uint32_t>(s.size()));
    v.insert(v.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& Raw(const std::vector<uint8_t>& b) {
    v.insert(v.end(), b.begin(), b.end());
    return *this;
  }
  Bytes& Record(uint8_t op, const Bytes& content) {
    U8(op).U64(content.v.size());
    return Raw(content.v);
  }
};

const std::vector<uint8_t> kMagic = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

Bytes SchemaRecordContent() {
  Bytes s;
  s.U16(1).Str("std_msgs/msg/String").Str("ros2msg").Str("string data");
  return s;
}

Bytes ChannelRecordContent() {
  Bytes meta;
  meta.Str("offered_qos_profiles").Str(kNamedQos);
  Bytes c;
  c.U16(3).U16(1).Str("/chatter").Str("cdr").U32(static_cast<uint32_t>(meta.v.size())).Raw(meta.v);
  return c;
}

Bytes MessageRecordContent(uint32_t sequence, uint64_t log_time, int seed) {
  Bytes m;
  m.U16(3).U32(sequence).U64(log_time).U64(log_time + 1).Raw(Payload(seed));
  return m;
}

// magic, Header, `body`, Data End (with `crc`, or the computed CRC when `crc` is 1), Footer
// without summary, magic.
std::vector<uint8_t> McapFile(const Bytes& body, uint32_t crc = 1) {
  Bytes f;
  f.Raw(kMagic);
  Bytes header;
  header.Str("ros2").Str("hand-written test");
  f.Record(0x01, header);
  f.Raw(body.v);
  const uint32_t data_crc = crc == 1 ? ComputeCrc32(f.v.data(), f.v.size()) : crc;
  f.Record(0x0F, Bytes().U32(data_crc));
  f.Record(0x02, Bytes().U64(0).U64(0).U32(0));
  f.Raw(kMagic);
  return f.v;
}

// Loose Schema, Channel and Message records (and unknown records to skip) read back: profile,
// schema, channel with its QoS, messages in log_time order, file order among equal times.
TEST_F(Rosbag2Test, McapReadsAFileWrittenByteByByte) {
  Bytes body;
  body.Record(0x03, SchemaRecordContent());
  body.Record(0x04, ChannelRecordContent());
  body.Record(0x05, MessageRecordContent(1, 30, 1));
  body.Record(0x05, MessageRecordContent(2, 10, 2));
  body.Record(0x90, Bytes().U64(42));  // an application record: skipped
  body.Record(0x05, MessageRecordContent(3, 20, 3));
  body.Record(0x05, MessageRecordContent(4, 10, 4));
  Bytes distro;
  distro.Str("ROS_DISTRO").Str("jazzy");
  body.Record(0x0C,
              Bytes().Str("rosbag2").U32(static_cast<uint32_t>(distro.v.size())).Raw(distro.v));
  for (const uint32_t crc : {0u, 1u}) {
    SCOPED_TRACE("data crc " + std::to_string(crc));
    const std::string path = Path("hand" + std::to_string(crc) + ".mcap");
    WriteBytes(path, McapFile(body, crc));
    McapReader r(path);
    EXPECT_EQ(r.profile(), "ros2");
    EXPECT_EQ(r.library(), "hand-written test");
    EXPECT_FALSE(r.has_summary());
    ASSERT_EQ(r.schemas().count(1), 1u);
    EXPECT_EQ(r.schemas().at(1).name, "std_msgs/msg/String");
    EXPECT_EQ(r.schemas().at(1).encoding, "ros2msg");
    ASSERT_EQ(r.channels().count(3), 1u);
    const McapChannel& c = r.channels().at(3);
    EXPECT_EQ(c.topic, "/chatter");
    EXPECT_EQ(c.schema_id, 1);
    EXPECT_EQ(c.message_encoding, "cdr");
    EXPECT_EQ(c.metadata.at("offered_qos_profiles"), kNamedQos);
    ASSERT_EQ(r.metadata().size(), 1u);
    EXPECT_EQ(r.metadata()[0].metadata.at("ROS_DISTRO"), "jazzy");
    EXPECT_EQ(r.statistics().message_count, 4u);
    EXPECT_EQ(r.statistics().message_start_time, 10u);
    EXPECT_EQ(r.statistics().message_end_time, 30u);
    std::vector<uint32_t> sequences;
    r.ForEach({}, [&](const McapMessage& m) {
      sequences.push_back(m.sequence);
      EXPECT_EQ(m.publish_time, m.log_time + 1);
      EXPECT_EQ(m.data, Payload(static_cast<int>(m.sequence)));
      return true;
    });
    EXPECT_EQ(sequences, (std::vector<uint32_t>{2, 4, 3, 1}));
  }
  // A wrong data section CRC is reported with its offset.
  WriteBytes(Path("badcrc.mcap"), McapFile(body, 0x12345678));
  const std::string error = ErrorOf([&] { McapReader r(Path("badcrc.mcap")); });
  EXPECT_TRUE(Contains(error, "data section CRC mismatch")) << error;
  EXPECT_TRUE(Contains(error, "at offset")) << error;
}

// A Chunk (no compression) written by hand: its records are read and its CRC checked; an
// unknown compression is refused naming it and the chunk's offset.
TEST_F(Rosbag2Test, McapReadsAHandWrittenChunk) {
  Bytes records;
  records.Record(0x03, SchemaRecordContent());
  records.Record(0x04, ChannelRecordContent());
  records.Record(0x05, MessageRecordContent(7, 50, 7));
  records.Record(0x05, MessageRecordContent(8, 40, 8));
  const auto chunk = [&](const std::string& compression, uint32_t crc) {
    Bytes c;
    c.U64(40).U64(50).U64(records.v.size()).U32(crc).Str(compression).U64(records.v.size());
    c.Raw(records.v);
    return Bytes().Record(0x06, c);
  };
  const uint32_t crc = ComputeCrc32(records.v.data(), records.v.size());
  WriteBytes(Path("chunk.mcap"), McapFile(chunk("", crc)));
  McapReader r(Path("chunk.mcap"));
  ASSERT_EQ(r.Chunks().size(), 1u);
  EXPECT_EQ(r.Chunks()[0].message_count, 2u);
  EXPECT_EQ(r.Chunks()[0].offset, 8u + 9u + 4u + 4u + 4u + 17u);
  std::vector<uint64_t> times;
  r.ForEach({3}, [&](const McapMessage& m) {
    times.push_back(m.log_time);
    return true;
  });
  EXPECT_EQ(times, (std::vector<uint64_t>{40, 50}));

  WriteBytes(Path("wrongcrc.mcap"), McapFile(chunk("", crc ^ 1)));
  EXPECT_TRUE(
      Contains(ErrorOf([&] { McapReader x(Path("wrongcrc.mcap")); }), "chunk CRC mismatch"));
  WriteBytes(Path("brotli.mcap"), McapFile(chunk("brotli", crc)));
  const std::string error = ErrorOf([&] { McapReader x(Path("brotli.mcap")); });
  EXPECT_TRUE(Contains(error, "unknown chunk compression 'brotli'")) << error;
  EXPECT_TRUE(Contains(error, "Chunk record at offset 46")) << error;
}

// Writes a file of three channels, many out-of-order messages and small chunks; returns the
// messages as written.
std::vector<McapMessage> WriteMcap(const std::string& path, McapCompression compression) {
  McapWriterOptions options;
  options.compression = compression;
  options.chunk_size = 300;
  McapWriter w(path, options);
  const uint16_t s = w.AddSchema("sensor_msgs/msg/Image", "ros2msg", "uint32 height\n");
  std::vector<uint16_t> channels;
  for (const char* topic : {"/a", "/b", "/c"}) {
    channels.push_back(w.AddChannel(s, topic, "cdr", {{"offered_qos_profiles", ""}}));
  }
  std::vector<McapMessage> written;
  std::mt19937 rng(3);
  for (uint32_t i = 0; i < 60; ++i) {
    McapMessage m;
    m.channel_id = channels[i % 3];
    m.sequence = i;
    m.log_time = 1000 + (rng() % 40) * 10;  // repeats and disorder
    m.publish_time = m.log_time;
    m.data = Payload(static_cast<int>(i), 10 + rng() % 50);
    w.Write(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data.data(), m.data.size());
    written.push_back(m);
  }
  w.AddMetadata("rosbag2", {{"ROS_DISTRO", "jazzy"}});
  w.Close();
  return written;
}

// Each compression round-trips: all messages, in stable log_time order, through several chunks
// with that compression, and the summary agrees with the data (the scan checks it).
TEST_F(Rosbag2Test, McapRoundTripsEachCompression) {
  for (const McapCompression c :
       {McapCompression::kNone, McapCompression::kLz4, McapCompression::kZstd}) {
    SCOPED_TRACE(std::string("compression '") + ToString(c) + "'");
    const std::string path = Path(std::string("rt_") + ToString(c) + ".mcap");
    std::vector<McapMessage> expected = WriteMcap(path, c);
    std::stable_sort(
        expected.begin(), expected.end(),
        [](const McapMessage& a, const McapMessage& b) { return a.log_time < b.log_time; });
    McapReader r(path);
    EXPECT_EQ(r.profile(), "ros2");
    EXPECT_TRUE(r.has_summary());
    EXPECT_EQ(r.channels().size(), 3u);
    EXPECT_EQ(r.statistics().message_count, 60u);
    EXPECT_EQ(r.statistics().channel_message_counts.at(1), 20u);
    ASSERT_EQ(r.metadata().size(), 1u);
    EXPECT_EQ(r.metadata()[0].name, "rosbag2");
    std::vector<McapMessage> got;
    r.ForEach({}, [&](const McapMessage& m) {
      got.push_back(m);
      return true;
    });
    ASSERT_EQ(got.size(), expected.size());
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].sequence, expected[i].sequence) << i;
      EXPECT_EQ(got[i].log_time, expected[i].log_time) << i;
      EXPECT_EQ(got[i].data, expected[i].data) << i;
    }
    ASSERT_GT(r.Chunks().size(), 3u);
    for (const McapChunkInfo& chunk : r.Chunks()) {
      EXPECT_EQ(chunk.compression, ToString(c));
      EXPECT_NE(chunk.uncompressed_crc, 0u);
      if (c != McapCompression::kNone) {
        EXPECT_NE(chunk.compressed_size, chunk.uncompressed_size);
      }
    }
    int on_b = 0;
    r.ForEach({2}, [&](const McapMessage& m) {
      EXPECT_EQ(m.channel_id, 2);
      return ++on_b < 5;
    });
    EXPECT_EQ(on_b, 5);
  }
}

// A byte flipped inside a chunk's records fails the chunk CRC; one in the summary, its CRC.
TEST_F(Rosbag2Test, McapDetectsFlippedBytes) {
  const std::string path = Path("flip.mcap");
  WriteMcap(path, McapCompression::kNone);
  const std::vector<uint8_t> good = ReadBytes(path);
  // 30 bytes into the records of the second chunk (an uncompressed chunk's records start 49
  // bytes into its record: opcode, length, times, size, CRC, "" and the records length).
  const uint64_t chunk = McapReader(path).Chunks().at(1).offset;
  std::vector<uint8_t> bad = good;
  bad[chunk + 49 + 30] ^= 0x40;
  WriteBytes(path, bad);
  const std::string error = ErrorOf([&] {
    McapReader r(path);
    r.ForEach({}, [](const McapMessage&) { return true; });
  });
  EXPECT_TRUE(Contains(error, "chunk CRC mismatch")) << error;

  // The summary offset records end the summary sections, which the Footer's CRC covers.
  bad = good;
  bad[bad.size() - 8 - 29 - 40] ^= 0x01;
  WriteBytes(path, bad);
  const std::string summary_error = ErrorOf([&] { McapReader r(path); });
  EXPECT_TRUE(Contains(summary_error, "summary CRC mismatch")) << summary_error;
}

// Truncated files, bad magic and empty files are refused, saying where.
TEST_F(Rosbag2Test, McapRefusesTruncatedFilesAndBadMagic) {
  const std::string path = Path("whole.mcap");
  WriteMcap(path, McapCompression::kZstd);
  const std::vector<uint8_t> good = ReadBytes(path);
  for (const size_t keep : {size_t{0}, size_t{5}, size_t{8}, size_t{30}, good.size() / 2,
                            good.size() - 9, good.size() - 1}) {
    SCOPED_TRACE("kept " + std::to_string(keep) + " bytes");
    WriteBytes(path, std::vector<uint8_t>(good.begin(), good.begin() + static_cast<long>(keep)));
    const std::string error = ErrorOf([&] { McapReader r(path); });
    EXPECT_TRUE(Contains(error, "offset")) << error;
    EXPECT_TRUE(keep < 8 || Contains(error, "truncated")) << error;
  }
  std::vector<uint8_t> bad = good;
  bad[1] = 'X';
  WriteBytes(path, bad);
  EXPECT_TRUE(Contains(ErrorOf([&] { McapReader r(path); }), "no MCAP magic"));
  // A record whose length runs past the end of the data.
  Bytes body;
  body.U8(0x05).U64(1u << 20).U64(0);
  WriteBytes(path, McapFile(body, 0));
  const std::string error = ErrorOf([&] { McapReader r(path); });
  EXPECT_TRUE(Contains(error, "runs past the Footer")) << error;
}

// ---------------------------------------------------------------------------------------------
// Rosbag2Writer and Rosbag2Reader

const std::vector<QosProfile> kCameraQos = {
    {Reliability::kReliable, Durability::kVolatile, History::kKeepLast, 10}};

// Writes a bag with a camera topic and a reward topic, messages out of time order; returns
// (topic, time, data) as written.
std::vector<std::tuple<size_t, int64_t, std::vector<uint8_t>>> WriteBag(
    const std::string& folder, const Rosbag2WriterOptions& options) {
  Rosbag2Writer w(folder, options);
  const size_t cam = w.AddTopic({"/cam/image_raw", "sensor_msgs/msg/Image", "cdr", kCameraQos, ""},
                                {"ros2msg", "uint32 height\nuint32 width\n"});
  const size_t reward = w.AddTopic({"/tevir/reward", "tevir_msgs/msg/Reward", "", {}, ""});
  std::vector<std::tuple<size_t, int64_t, std::vector<uint8_t>>> written;
  const int64_t t0 = 1700000000000000000;
  for (int i = 0; i < 40; ++i) {
    const size_t topic = i % 4 == 0 ? reward : cam;
    const int64_t t = t0 + ((i * 7) % 20) * 50000000;
    written.emplace_back(topic, t, Payload(i, 100 + static_cast<size_t>(i)));
    w.Write(topic, t, std::get<2>(written.back()));
  }
  w.Close();
  return written;
}

void ExpectSameBag(Rosbag2Reader& r,
                   std::vector<std::tuple<size_t, int64_t, std::vector<uint8_t>>> written) {
  std::stable_sort(written.begin(), written.end(),
                   [](const auto& a, const auto& b) { return std::get<1>(a) < std::get<1>(b); });
  ASSERT_EQ(r.topics().size(), 2u);
  EXPECT_EQ(r.topics()[0].metadata.name, "/cam/image_raw");
  EXPECT_EQ(r.topics()[0].metadata.type, "sensor_msgs/msg/Image");
  EXPECT_EQ(r.topics()[0].metadata.serialization_format, "cdr");
  EXPECT_EQ(r.topics()[0].metadata.qos, kCameraQos);
  EXPECT_EQ(r.topics()[0].message_count, 30u);
  EXPECT_EQ(r.topics()[1].metadata.name, "/tevir/reward");
  EXPECT_EQ(r.topics()[1].metadata.serialization_format, "cdr");
  EXPECT_TRUE(r.topics()[1].metadata.qos.empty());
  EXPECT_EQ(r.topics()[1].message_count, 10u);
  EXPECT_EQ(r.message_count(), 40u);
  EXPECT_EQ(r.start_ns(), 1700000000000000000);
  EXPECT_EQ(r.duration_ns(), 19 * 50000000);
  std::vector<std::tuple<size_t, int64_t, std::vector<uint8_t>>> read;
  r.ForEach({}, [&](size_t topic, int64_t t, const std::vector<uint8_t>& cdr) {
    read.emplace_back(topic, t, cdr);
    return true;
  });
  EXPECT_EQ(read, written);
  size_t rewards = 0;
  r.ForEach({"/tevir/reward"}, [&](size_t topic, int64_t, const std::vector<uint8_t>&) {
    EXPECT_EQ(topic, 1u);
    ++rewards;
    return true;
  });
  EXPECT_EQ(rewards, 10u);
  EXPECT_TRUE(Contains(ErrorOf([&] {
                         r.ForEach({"/nope"}, [](size_t, int64_t, const std::vector<uint8_t>&) {
                           return true;
                         });
                       }),
                       "has no topic '/nope' (it has /cam/image_raw, /tevir/reward)"));
}

// sqlite3: Humble's layout (metadata 5, schema 3), metadata.yaml with correct counts, and the
// same messages back; the folder is never overwritten.
TEST_F(Rosbag2Test, WriterSqlite3RoundTrip) {
  const std::string folder = Path("bag_sqlite");
  const auto written = WriteBag(folder, {});
  EXPECT_TRUE(fs::exists(folder + "/bag_sqlite_0.db3"));
  const BagMetadata m = ReadMetadataFile(folder + "/metadata.yaml");
  EXPECT_EQ(m.version, 5);
  EXPECT_EQ(m.storage_identifier, "sqlite3");
  EXPECT_EQ(m.message_count, 40u);
  EXPECT_EQ(m.relative_file_paths, std::vector<std::string>{"bag_sqlite_0.db3"});
  ASSERT_EQ(m.files.size(), 1u);
  EXPECT_EQ(m.files[0].message_count, 40u);
  EXPECT_EQ(m.files[0].starting_time_ns, 1700000000000000000);
  const Sqlite3Reader db(folder + "/bag_sqlite_0.db3");
  EXPECT_EQ(db.schema_version(), 3);
  EXPECT_EQ(db.ros_distro(), "humble");
  EXPECT_EQ(db.metadata_version(), 5);
  EXPECT_EQ(YAML::Load(db.metadata_yaml())["message_count"].as<int>(), 40);
  EXPECT_TRUE(Contains(db.topics()[0].offered_qos_profiles, "reliability: 1"));

  Rosbag2Reader r(folder);
  EXPECT_EQ(r.storage_identifier(), "sqlite3");
  EXPECT_EQ(r.metadata_version(), 5);
  ExpectSameBag(r, written);
  EXPECT_THROW(Rosbag2Writer(folder, {}), BagError);
}

// mcap: Jazzy's conventions (metadata 9, QoS names), schema with the definition, channel
// metadata, the rosbag2 record; the same messages back.
TEST_F(Rosbag2Test, WriterMcapRoundTrip) {
  const std::string folder = Path("bag_mcap");
  Rosbag2WriterOptions options;
  options.storage_identifier = "mcap";
  options.mcap_chunk_size = 2000;
  const auto written = WriteBag(folder, options);
  const BagMetadata m = ReadMetadataFile(folder + "/metadata.yaml");
  EXPECT_EQ(m.version, 9);
  EXPECT_EQ(m.ros_distro, "jazzy");
  EXPECT_EQ(m.storage_identifier, "mcap");
  EXPECT_EQ(m.relative_file_paths, std::vector<std::string>{"bag_mcap_0.mcap"});
  McapReader mcap(folder + "/bag_mcap_0.mcap");
  EXPECT_EQ(mcap.profile(), "ros2");
  EXPECT_GT(mcap.Chunks().size(), 1u);
  EXPECT_EQ(mcap.Chunks()[0].compression, "zstd");
  ASSERT_EQ(mcap.schemas().size(), 2u);
  EXPECT_EQ(mcap.schemas().at(1).encoding, "ros2msg");
  const McapChannel& cam = mcap.channels().at(1);
  EXPECT_EQ(cam.message_encoding, "cdr");
  EXPECT_TRUE(Contains(cam.metadata.at("offered_qos_profiles"), "reliability: reliable"));
  EXPECT_EQ(cam.metadata.count("topic_type_hash"), 1u);
  ASSERT_EQ(mcap.metadata().size(), 1u);
  EXPECT_EQ(mcap.metadata()[0].name, "rosbag2");
  EXPECT_EQ(mcap.metadata()[0].metadata.at("ROS_DISTRO"), "jazzy");
  EXPECT_TRUE(Contains(mcap.metadata()[0].metadata.at("serialized_metadata"), "message_count: 40"));

  Rosbag2Reader r(folder);
  EXPECT_EQ(r.storage_identifier(), "mcap");
  EXPECT_EQ(r.metadata_version(), 9);
  EXPECT_EQ(r.mcap_profile(), "ros2");
  EXPECT_EQ(r.topics()[0].definition.encoding, "ros2msg");
  EXPECT_EQ(r.topics()[0].definition.text, "uint32 height\nuint32 width\n");
  ExpectSameBag(r, written);

  // Humble's metadata version on mcap writes the QoS as integers.
  Rosbag2WriterOptions humble = options;
  humble.metadata_version = 5;
  WriteBag(Path("bag_mcap5"), humble);
  const BagMetadata m5 = ReadMetadataFile(Path("bag_mcap5") + "/metadata.yaml");
  EXPECT_EQ(m5.version, 5);
  McapReader mcap5(Path("bag_mcap5") + "/bag_mcap5_0.mcap");
  EXPECT_TRUE(
      Contains(mcap5.channels().at(1).metadata.at("offered_qos_profiles"), "reliability: 1"));
}

// Without metadata.yaml the folder's one storage file is read, its metadata derived; a single
// file path is read too; two files without metadata.yaml are refused.
TEST_F(Rosbag2Test, ReaderWithoutMetadataFile) {
  for (const std::string storage : {"sqlite3", "mcap"}) {
    SCOPED_TRACE(storage);
    const std::string folder = Path("nometa_" + storage);
    Rosbag2WriterOptions options;
    options.storage_identifier = storage;
    const auto written = WriteBag(folder, options);
    fs::remove(folder + "/metadata.yaml");
    Rosbag2Reader r(folder);
    EXPECT_FALSE(r.has_metadata_file());
    EXPECT_EQ(r.metadata_version(), 0);
    EXPECT_EQ(r.storage_identifier(), storage);
    ExpectSameBag(r, written);
    Rosbag2Reader single(r.files()[0]);
    EXPECT_EQ(single.message_count(), 40u);
  }
  fs::copy_file(Path("nometa_mcap/nometa_mcap_0.mcap"), Path("nometa_sqlite3/extra.mcap"));
  EXPECT_TRUE(Contains(ErrorOf([&] { Rosbag2Reader r(Path("nometa_sqlite3")); }),
                       "has no metadata.yaml and 2 .db3/.mcap files"));
}

// A bag split over two files (raw SQL, Humble's layout) is read in time order across them;
// compressed bags and missing files are refused.
TEST_F(Rosbag2Test, ReaderMergesSplitFilesAndRefusesWhatItCannotRead) {
  const std::string folder = Path("split");
  fs::create_directories(folder);
  MakeRosbag2Db(folder + "/split_0.db3", 3, {{1, 100}, {2, 150}, {1, 300}});
  MakeRosbag2Db(folder + "/split_1.db3", 3, {{1, 200}, {2, 250}, {1, 150}});
  std::string meta = MetadataText(5);
  meta.replace(meta.find("    - bag_0.db3\n"), 16, "    - split_0.db3\n    - split_1.db3\n");
  std::ofstream(folder + "/metadata.yaml") << meta;
  Rosbag2Reader r(folder);
  EXPECT_EQ(r.files().size(), 2u);
  EXPECT_EQ(r.topics().size(), 3u);  // two from metadata.yaml, /joint_states from the files
  EXPECT_EQ(r.TopicIndex("/joint_states"), 2);
  EXPECT_EQ(r.topics()[2].message_count, 2u);
  std::vector<int64_t> times;
  std::vector<size_t> topics;
  r.ForEach({}, [&](size_t topic, int64_t t, const std::vector<uint8_t>&) {
    times.push_back(t);
    topics.push_back(topic);
    return true;
  });
  EXPECT_EQ(times, (std::vector<int64_t>{100, 150, 150, 200, 250, 300}));
  EXPECT_EQ(topics, (std::vector<size_t>{0, 2, 0, 0, 2, 0}));
  times.clear();
  r.ForEach({"/joint_states"}, [&](size_t, int64_t t, const std::vector<uint8_t>&) {
    times.push_back(t);
    return true;
  });
  EXPECT_EQ(times, (std::vector<int64_t>{150, 250}));

  std::string compressed = meta;
  compressed.replace(compressed.find("compression_mode: \"\""), 20, "compression_mode: file");
  std::ofstream(folder + "/metadata.yaml", std::ios::trunc) << compressed;
  EXPECT_TRUE(Contains(ErrorOf([&] { Rosbag2Reader x(folder); }), "is compressed"));
  std::ofstream(folder + "/metadata.yaml", std::ios::trunc) << meta;
  fs::remove(folder + "/split_1.db3");
  EXPECT_TRUE(Contains(ErrorOf([&] { Rosbag2Reader x(folder); }),
                       "lists 'split_1.db3', which is not in the folder"));
}

// ---------------------------------------------------------------------------------------------
// tevir-bag info

// Runs a command; returns its exit status and standard output.
std::pair<int, std::string> RunCommand(const std::string& command) {
  std::FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Folders, .mcap and rosbag2 .db3 files are rosbag2; tevir bags and other files are not.
TEST_F(Rosbag2Test, TellsRosbag2FromTevirBags) {
  Rosbag2WriterOptions options;
  options.storage_identifier = "mcap";
  WriteBag(Path("b"), options);
  EXPECT_TRUE(IsRosbag2Path(Path("b")));
  EXPECT_TRUE(IsRosbag2Path(Path("b/b_0.mcap")));
  MakeRosbag2Db(Path("foxy.db3"), 2);
  EXPECT_TRUE(IsRosbag2Path(Path("foxy.db3")));
  { BagWriter w(Path("tevir.db3"), "{}"); }
  EXPECT_FALSE(IsRosbag2Path(Path("tevir.db3")));
  std::ofstream(Path("x.txt")) << "text";
  EXPECT_FALSE(IsRosbag2Path(Path("x.txt")));
  EXPECT_THROW(IsRosbag2Path(Path("missing")), BagError);
}

// The info text and JSON list storage, version, counts, start, duration and per-topic
// name, type, count and QoS summary; the tool prints them for a folder and an .mcap file.
TEST_F(Rosbag2Test, InfoPrintsTopicsAndQos) {
  WriteBag(Path("info"), {});
  const Rosbag2Reader r(Path("info"));
  const std::string text = Rosbag2InfoText(r);
  EXPECT_TRUE(Contains(text, "storage:   sqlite3, metadata version 5")) << text;
  EXPECT_TRUE(Contains(text, "messages:  40")) << text;
  EXPECT_TRUE(Contains(text, "start:     1700000000.000000000 s (2023-11-14 22:13:20.000 UTC)"))
      << text;
  EXPECT_TRUE(Contains(text, "duration:  0.950 s")) << text;
  EXPECT_TRUE(Contains(text, "/cam/image_raw")) << text;
  EXPECT_TRUE(Contains(text, "sensor_msgs/msg/Image")) << text;
  EXPECT_TRUE(Contains(text, "30  reliable/volatile/keep_last 10")) << text;
  EXPECT_TRUE(Contains(text, "10  -")) << text;
  const auto json = nlohmann::json::parse(Rosbag2InfoJson(r));
  EXPECT_EQ(json["storage"], "sqlite3");
  EXPECT_EQ(json["metadata_version"], 5);
  EXPECT_EQ(json["messages"], 40);
  EXPECT_EQ(json["topics"][0]["name"], "/cam/image_raw");
  EXPECT_EQ(json["topics"][0]["count"], 30);
  EXPECT_EQ(json["topics"][0]["qos"][0]["reliability"], "reliable");
  EXPECT_EQ(json["topics"][0]["qos_summary"], "reliable/volatile/keep_last 10");

  const auto [status, out] = RunCommand(std::string(TEVIR_BAG_BIN) + " info " + Path("info"));
  EXPECT_EQ(status, 0) << out;
  EXPECT_TRUE(Contains(out, "reliable/volatile/keep_last 10")) << out;
  Rosbag2WriterOptions options;
  options.storage_identifier = "mcap";
  WriteBag(Path("info_mcap"), options);
  const auto [mcap_status, mcap_out] =
      RunCommand(std::string(TEVIR_BAG_BIN) + " info --json " + Path("info_mcap/info_mcap_0.mcap"));
  EXPECT_EQ(mcap_status, 0) << mcap_out;
  const auto mcap_json = nlohmann::json::parse(mcap_out);
  EXPECT_EQ(mcap_json["storage"], "mcap");
  EXPECT_EQ(mcap_json["mcap_profile"], "ros2");
  EXPECT_EQ(mcap_json["metadata_version"], 0);
  EXPECT_EQ(mcap_json["topics"][1]["name"], "/tevir/reward");
  EXPECT_EQ(mcap_json["topics"][1]["count"], 10);
}

}  // namespace
}  // namespace tevir::bag::rosbag2
