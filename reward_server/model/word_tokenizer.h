#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace tevir {

/// The text encoder's own tokenizer (no pretrained tokenizer can be downloaded here): words,
/// lower-cased, split on anything that is not a letter, digit or apostrophe. Ids 0..3 are
/// reserved: <pad>, <unk>, <bos>, <eos>; words get ids in the order they were first seen.
/// Immutable after construction; safe to share between threads.
class WordTokenizer {
 public:
  static constexpr int kPad = 0;
  static constexpr int kUnk = 1;
  static constexpr int kBos = 2;
  static constexpr int kEos = 3;

  /// A vocabulary of every word in `corpus` (deterministic: first occurrence order).
  static WordTokenizer Build(const std::vector<std::string>& corpus);
  /// From a saved vocabulary (ToJson()); throws InvalidArgument if it is malformed.
  static WordTokenizer FromJson(const nlohmann::json& vocabulary);

  /// The words of `text`, normalised.
  static std::vector<std::string> Words(const std::string& text);
  /// <bos> word ids <eos>, padded with <pad> or cut (keeping <eos>) to exactly `length` ids.
  /// Unknown words map to <unk>. Throws InvalidArgument if length < 2.
  std::vector<int> Encode(const std::string& text, int length) const;
  /// Number of ids, reserved ones included.
  int size() const { return static_cast<int>(words_.size()); }
  /// The vocabulary as a JSON array of words (index = id), for the bundle manifest.
  nlohmann::json ToJson() const;

 private:
  std::vector<std::string> words_;
  std::map<std::string, int> ids_;
};

}  // namespace tevir
