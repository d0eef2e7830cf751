#include "reward_server/model/text_encoder.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "base/check.h"

namespace tevir {
namespace {

const std::vector<std::string> kTexts = {"Open a drawer.", "Pull the drawer open.",
                                         "Press a button.", "Push the button down."};
const std::vector<int> kLabels = {0, 0, 1, 1};

TextEncoderConfig Small() {
  TextEncoderConfig c;
  c.word_dim = 8;
  c.hidden = 16;
  c.dim = 6;
  c.classes = 2;
  c.word_dropout = 0.0;
  return c;
}

// Embeddings have dim() values and unit length, unknown words included.
TEST(TextEncoderTest, EmbeddingShape) {
  const LearnedTextEncoder encoder(WordTokenizer::Build(kTexts), Small(), 1);
  const auto e = encoder.Embed("Open a drawer.");
  ASSERT_EQ(e.size(), 6u);
  double norm = 0;
  for (float x : e) norm += x * x;
  EXPECT_NEAR(std::sqrt(norm), 1.0, 1e-5);
  EXPECT_EQ(encoder.Embed("entirely unseen words").size(), 6u);
  EXPECT_NE(encoder.id().find("bow-mlp"), std::string::npos);
  const TextEncoder& as_interface = encoder;
  EXPECT_EQ(as_interface.dim(), 6);
}

// Training separates the two tasks' paraphrases, and a held-out paraphrase sharing words with
// its task lands in it.
TEST(TextEncoderTest, TrainingSeparatesTasks) {
  LearnedTextEncoder encoder(WordTokenizer::Build(kTexts), Small(), 2);
  const double first = encoder.TrainStep(kTexts, kLabels, 0);
  double last = first;
  for (int i = 1; i < 60; ++i) last = encoder.TrainStep(kTexts, kLabels, static_cast<uint64_t>(i));
  EXPECT_LT(last, 0.3 * first);
  for (size_t i = 0; i < kTexts.size(); ++i) EXPECT_EQ(encoder.Classify(kTexts[i]), kLabels[i]);
  EXPECT_EQ(encoder.Classify("Open the drawer fully."), 0);
  EXPECT_THROW(encoder.TrainStep(kTexts, {0, 1}, 0), InvalidArgument);
  EXPECT_THROW(encoder.TrainStep({"x"}, {5}, 0), InvalidArgument);
}

// Save/Load keeps the embeddings; sizes that disagree with the manifest are named.
TEST(TextEncoderTest, SaveLoadChecksSizes) {
  const LearnedTextEncoder encoder(WordTokenizer::Build(kTexts), Small(), 3);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tevir_text_" + std::to_string(::getpid()) + ".pt"))
                               .string();
  encoder.Save(path);
  const LearnedTextEncoder loaded =
      LearnedTextEncoder::Load(path, WordTokenizer::Build(kTexts), Small());
  EXPECT_EQ(loaded.Embed("Press a button."), encoder.Embed("Press a button."));
  TextEncoderConfig other = Small();
  other.dim = 7;
  try {
    LearnedTextEncoder::Load(path, WordTokenizer::Build(kTexts), other);
    FAIL() << "mismatched size accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("dim is 6"), std::string::npos) << e.what();
  }
  try {
    LearnedTextEncoder::Load(path, WordTokenizer::Build({"one two"}), Small());
    FAIL() << "another vocabulary accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("vocabulary"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace tevir
