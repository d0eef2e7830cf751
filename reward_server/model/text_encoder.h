#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "reward_server/model/word_tokenizer.h"

namespace tevir {

/// Maps an instruction to the embedding the video model is conditioned on (DESIGN.md §3).
/// Another encoder (a pretrained one, say) plugs in by implementing this; the video model only
/// needs dim() to match its text_dim. Implementations are immutable after construction, so
/// Embed may be called from several threads at once.
class TextEncoder {
 public:
  virtual ~TextEncoder() = default;
  /// Identifies the encoder and its sizes; goes into the bundle manifest.
  virtual std::string id() const = 0;
  /// Length of an embedding.
  virtual int dim() const = 0;
  /// The embedding of `text` (dim() floats).
  virtual std::vector<float> Embed(const std::string& text) const = 0;
};

/// Sizes of the project's own text encoder.
struct TextEncoderConfig {
  int max_tokens = 16;  ///< <bos> words <eos>, padded or cut
  int word_dim = 64;    ///< word embedding size
  int hidden = 128;
  int dim = 64;               ///< output embedding size (unit length)
  int classes = 11;           ///< tasks of the classification head used to train it
  double word_dropout = 0.2;  ///< training replaces this share of words with <unk>
  double learning_rate = 3e-3;
  void Validate() const;
};

/// The project's own small text encoder: word embeddings averaged over the words, a two-layer
/// MLP and unit-length normalisation. It is trained to tell the tasks apart from their
/// paraphrases (a classification head over the embedding, with word dropout so that unseen
/// words matter less); the video model is then trained on its frozen embeddings.
class LearnedTextEncoder final : public TextEncoder {
 public:
  LearnedTextEncoder(WordTokenizer tokenizer, const TextEncoderConfig& config, uint64_t seed);
  ~LearnedTextEncoder() override;
  LearnedTextEncoder(LearnedTextEncoder&&) noexcept;
  LearnedTextEncoder& operator=(LearnedTextEncoder&&) noexcept;

  std::string id() const override;
  int dim() const override { return config_.dim; }
  std::vector<float> Embed(const std::string& text) const override;
  /// The task the classification head picks for `text` (an index into the training labels).
  int Classify(const std::string& text) const;

  /// One Adam step of cross-entropy on (text, label) pairs, word dropout drawn from `seed`;
  /// returns the loss.
  double TrainStep(const std::vector<std::string>& texts, const std::vector<int>& labels,
                   uint64_t seed);

  /// Weights and sizes (the vocabulary is kept by the bundle manifest). Load checks the sizes
  /// against `config` and the tokenizer and throws InvalidArgument saying what is wrong.
  void Save(const std::string& path) const;
  static LearnedTextEncoder Load(const std::string& path, WordTokenizer tokenizer,
                                 const TextEncoderConfig& config);

  const TextEncoderConfig& config() const { return config_; }
  const WordTokenizer& tokenizer() const { return tokenizer_; }

 private:
  struct Impl;
  WordTokenizer tokenizer_;
  TextEncoderConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tevir
