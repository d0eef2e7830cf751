#include "clients/bag/bag_file.h"

#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace tevir::bag {
namespace {

namespace fs = std::filesystem;

class BagFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tevir_bagfile_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A bag with two topics and a few messages out of time order.
  std::string MakeBag(const std::string& name) {
    const std::string path = (dir_ / name).string();
    BagWriter w(path, R"({"tool":"test"})");
    const int64_t a =
        w.AddTopic({0, "tevir/observation", "tevir_msg::Observation", "cdr", "{}"}, "idl");
    const int64_t b = w.AddTopic({0, "tevir/reward", "tevir_msg::Reward", "cdr", "{}"}, "idl");
    w.Write({0, a, 300, 30, "env", 1, {1, 2, 3}});
    w.Write({0, a, 100, 10, "env", 1, {4}});
    w.Write({0, b, 200, 20, "env", 2, {5, 6}});
    w.Commit();
    w.Write({0, b, 400, 40, "other", 1, {7}});
    return path;
  }

  fs::path dir_;
};

// What is written reads back: topics, counts, bytes, time range, episodes, order by time.
TEST_F(BagFileTest, WriteAndRead) {
  const std::string path = MakeBag("ok.db3");
  const BagReader r(path);
  ASSERT_EQ(r.topics().size(), 2u);
  EXPECT_EQ(r.topics()[0].name, "tevir/observation");
  const BagSummary s = r.Summary();
  EXPECT_EQ(s.messages, 4);
  EXPECT_EQ(s.topics[0].count, 2);
  EXPECT_EQ(s.topics[0].bytes, 4);
  EXPECT_EQ(s.start_ns, 100);
  EXPECT_EQ(s.end_ns, 400);
  EXPECT_EQ(s.episodes.at("env#1"), 2);
  EXPECT_EQ(s.episodes.at("other#1"), 1);
  EXPECT_EQ(s.metadata, R"({"tool":"test"})");
  std::vector<int64_t> times;
  r.ForEach({}, 0, [&](const BagMessage& m) {
    times.push_back(m.timestamp);
    return true;
  });
  EXPECT_EQ(times, (std::vector<int64_t>{100, 200, 300, 400}));
  times.clear();
  r.ForEach({r.topics()[1].id}, 250, [&](const BagMessage& m) {
    times.push_back(m.timestamp);
    EXPECT_EQ(m.source_timestamp, 40);
    EXPECT_EQ(m.data, std::vector<uint8_t>{7});
    return true;
  });
  EXPECT_EQ(times, (std::vector<int64_t>{400}));
  const auto ep = r.Episode(r.topics()[0].id, "env", 1);
  ASSERT_EQ(ep.size(), 2u);
  EXPECT_EQ(ep[0].data, std::vector<uint8_t>{4});
}

// The index lists a topic's messages in time order without data; Messages() fetches by id.
TEST_F(BagFileTest, IndexAndMessagesById) {
  const std::string path = MakeBag("index.db3");
  const BagReader r(path);
  const std::vector<BagIndexEntry> index = r.Index(r.topics()[0].id);
  ASSERT_EQ(index.size(), 2u);
  EXPECT_EQ(index[0].timestamp, 100);
  EXPECT_EQ(index[1].timestamp, 300);
  EXPECT_EQ(index[0].source, "env");
  EXPECT_EQ(index[0].episode, 1u);
  const auto messages = r.Messages({index[1].id, index[0].id});
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_EQ(messages[0].data, (std::vector<uint8_t>{1, 2, 3}));
  EXPECT_EQ(messages[1].data, std::vector<uint8_t>{4});
  EXPECT_TRUE(r.Index(r.topics()[1].id + 10).empty());
  EXPECT_THROW(r.Messages({12345}), BagError);
}

// An existing file is never overwritten.
TEST_F(BagFileTest, RefusesToOverwrite) {
  const std::string path = MakeBag("once.db3");
  EXPECT_THROW(BagWriter(path, "{}"), BagError);
}

// Files that are not bags are refused with a message that says why.
TEST_F(BagFileTest, RefusesBadFiles) {
  auto message = [](const std::string& path) {
    try {
      BagReader r(path);
    } catch (const BagError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  // Not SQLite at all.
  const std::string text = (dir_ / "notes.txt").string();
  std::ofstream(text) << "hello, this is not a database\n";
  EXPECT_NE(message(text).find("not a SQLite database"), std::string::npos) << message(text);
  // SQLite, but another schema.
  const std::string other = (dir_ / "other.db3").string();
  sqlite3* db = nullptr;
  sqlite3_open(other.c_str(), &db);
  sqlite3_exec(db, "CREATE TABLE t(x INTEGER); INSERT INTO t VALUES (1);", nullptr, nullptr,
               nullptr);
  sqlite3_close(db);
  EXPECT_NE(message(other).find("not a readable tevir bag"), std::string::npos) << message(other);
  // A bag of another schema version.
  const std::string old = MakeBag("old.db3");
  sqlite3_open(old.c_str(), &db);
  sqlite3_exec(db, "UPDATE schema SET schema_version = 2", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_NE(message(old).find("schema version 2"), std::string::npos) << message(old);
  // Truncated: half of a real bag (checkpointed, so the data lives in the main file).
  const std::string full = (dir_ / "full.db3").string();
  {
    BagWriter w(full, "{}");
    const int64_t t =
        w.AddTopic({0, "tevir/observation", "tevir_msg::Observation", "cdr", "{}"}, "idl");
    for (int i = 0; i < 2000; ++i) w.Write({0, t, i, i, "env", 1, std::vector<uint8_t>(512, 7)});
  }
  const std::string cut = (dir_ / "cut.db3").string();
  {
    std::ifstream in(full, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    ASSERT_GT(bytes.size(), 100000u);
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_NE(message(cut).find("not a readable tevir bag"), std::string::npos) << message(cut);
  EXPECT_NE(message((dir_ / "missing.db3").string()).find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace tevir::bag
