#include "reward_server/model/paraphrases.h"

#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "base/check.h"
#include "reward_server/model/word_tokenizer.h"

namespace tevir {
namespace {

// The shipped file has the eleven tasks, at least ten training paraphrases each (the paper's
// instruction first) and held-out ones, whose words the training vocabulary mostly covers.
TEST(ParaphrasesTest, ShippedFileIsComplete) {
  const auto all = LoadParaphrases(std::string(TEVIR_SOURCE_DIR) + "/models/text/paraphrases.json");
  const std::map<std::string, std::string> paper = {
      {"button-press-topdown", "Press a button from the top."},
      {"button-press", "Press a button."},
      {"coffee-button", "Push a button on the coffee machine."},
      {"door-close", "Close a door."},
      {"door-open", "Open a door."},
      {"drawer-close", "Close a drawer."},
      {"drawer-open", "Open a drawer."},
      {"handle-press-side", "Press a handle down sideways."},
      {"handle-press", "Press a handle down."},
      {"window-close", "Close a window."},
      {"window-open", "Open a window."}};
  ASSERT_EQ(all.size(), paper.size());
  std::vector<std::string> corpus;
  for (const auto& [task, text] : paper) {
    const TaskParaphrases& p = all.at(task);
    EXPECT_GE(p.train.size(), 10u) << task;
    EXPECT_GE(p.heldout.size(), 3u) << task;
    EXPECT_EQ(p.train.front(), text) << task;
    corpus.insert(corpus.end(), p.train.begin(), p.train.end());
  }
  const WordTokenizer t = WordTokenizer::Build(corpus);
  int words = 0;
  int unknown = 0;
  for (const auto& [task, p] : all) {
    for (const std::string& s : p.heldout) {
      for (int id : t.Encode(s, 32)) {
        if (id == WordTokenizer::kPad || id == WordTokenizer::kBos || id == WordTokenizer::kEos) {
          continue;
        }
        ++words;
        unknown += id == WordTokenizer::kUnk ? 1 : 0;
      }
    }
  }
  EXPECT_LT(unknown * 10, words) << unknown << " of " << words << " held-out words unknown";
}

// Malformed files are refused with the file and task named.
// A task finds its own entry, or the one whose first sentence is its instruction.
TEST(ParaphrasesTest, KeyOfASharedSceneTaskIsItsSkill) {
  std::map<std::string, TaskParaphrases> para;
  para["drawer-open"].train = {"Open a drawer.", "Pull the drawer out."};
  para["window-close"].train = {"Close a window.", "Shut the window."};
  EXPECT_EQ(ParaphraseKey(para, "drawer-open", "anything"), "drawer-open");
  EXPECT_EQ(ParaphraseKey(para, "desk-a-drawer-open", "Open a drawer."), "drawer-open");
  EXPECT_EQ(ParaphraseKey(para, "desk-a-window-close", "Close a window."), "window-close");
  // Only the first sentence names the skill; an unknown instruction is an error naming the task.
  EXPECT_THROW(ParaphraseKey(para, "desk-a-x", "Shut the window."), InvalidArgument);
  try {
    ParaphraseKey(para, "desk-z-press", "Press it.");
    ADD_FAILURE();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("desk-z-press"), std::string::npos);
  }
}

TEST(ParaphrasesTest, RefusesBadFiles) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string path = (dir / ("tevir_para_" + std::to_string(::getpid()) + ".json")).string();
  auto message = [&](const std::string& text) {
    std::ofstream(path) << text;
    try {
      LoadParaphrases(path, 2);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(message(R"({"tasks": {"x": {"train": ["a"], "heldout": []}}})").find("task 'x' has 1"),
            std::string::npos);
  EXPECT_NE(message(R"({"tasks": {"x": {"train": ["a", "b"], "heldout": ["a"]}}})").find("twice"),
            std::string::npos);
  EXPECT_NE(message(R"({"tasks": {"x": {"train": ["a", "b"]}}})").find("heldout"),
            std::string::npos);
  EXPECT_EQ(message(R"({"tasks": {"x": {"train": ["a", "b"], "heldout": ["c"]}}})"), "accepted");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tevir
