#include "reward_server/model/word_tokenizer.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "base/check.h"

namespace tevir {
namespace {

// Words are lower-cased and split on punctuation; apostrophes stay inside words.
TEST(WordTokenizerTest, NormalisesWords) {
  EXPECT_EQ(WordTokenizer::Words("Open a drawer."),
            (std::vector<std::string>{"open", "a", "drawer"}));
  EXPECT_EQ(WordTokenizer::Words("  Press the coffee maker's BUTTON!! "),
            (std::vector<std::string>{"press", "the", "coffee", "maker's", "button"}));
  EXPECT_TRUE(WordTokenizer::Words("...").empty());
}

// Encoding frames the words with <bos>/<eos>, pads or cuts to the length, maps unknown words.
TEST(WordTokenizerTest, EncodesToFixedLength) {
  const WordTokenizer t = WordTokenizer::Build({"Open a drawer.", "Close a drawer."});
  EXPECT_EQ(t.size(), 4 + 4);  // reserved + open, a, drawer, close
  EXPECT_EQ(t.Encode("Open a drawer.", 7), (std::vector<int>{2, 4, 5, 6, 3, 0, 0}));
  EXPECT_EQ(t.Encode("open the window", 6), (std::vector<int>{2, 4, 1, 1, 3, 0}));
  EXPECT_EQ(t.Encode("close a drawer open a drawer", 4), (std::vector<int>{2, 7, 5, 3}));
  EXPECT_THROW(t.Encode("x", 1), InvalidArgument);
}

// The vocabulary round-trips through JSON, and malformed vocabularies are refused.
TEST(WordTokenizerTest, JsonRoundTrip) {
  const WordTokenizer t = WordTokenizer::Build({"Push the button.", "Press a handle down."});
  const WordTokenizer back = WordTokenizer::FromJson(t.ToJson());
  EXPECT_EQ(back.size(), t.size());
  EXPECT_EQ(back.Encode("Press the handle.", 8), t.Encode("Press the handle.", 8));
  EXPECT_THROW(WordTokenizer::FromJson(nlohmann::json::parse(R"(["<pad>"])")), InvalidArgument);
  EXPECT_THROW(WordTokenizer::FromJson(nlohmann::json::parse(R"(["a","<unk>","<bos>","<eos>"])")),
               InvalidArgument);
  EXPECT_THROW(WordTokenizer::FromJson(
                   nlohmann::json::parse(R"(["<pad>","<unk>","<bos>","<eos>","x","x"])")),
               InvalidArgument);
}

}  // namespace
}  // namespace tevir
