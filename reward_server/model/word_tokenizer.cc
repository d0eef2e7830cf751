#include "reward_server/model/word_tokenizer.h"

#include <cctype>

#include <nlohmann/json.hpp>

#include "base/check.h"

namespace tevir {
namespace {

const std::vector<std::string> kReserved = {"<pad>", "<unk>", "<bos>", "<eos>"};

}  // namespace

std::vector<std::string> WordTokenizer::Words(const std::string& text) {
  std::vector<std::string> out;
  std::string word;
  for (const char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '\'') {
      word += static_cast<char>(std::tolower(u));
    } else if (!word.empty()) {
      out.push_back(word);
      word.clear();
    }
  }
  if (!word.empty()) out.push_back(word);
  return out;
}

WordTokenizer WordTokenizer::Build(const std::vector<std::string>& corpus) {
  WordTokenizer t;
  for (const std::string& r : kReserved) {
    t.ids_[r] = static_cast<int>(t.words_.size());
    t.words_.push_back(r);
  }
  for (const std::string& text : corpus) {
    for (const std::string& w : Words(text)) {
      if (t.ids_.emplace(w, static_cast<int>(t.words_.size())).second) t.words_.push_back(w);
    }
  }
  return t;
}

WordTokenizer WordTokenizer::FromJson(const nlohmann::json& vocabulary) {
  TEVIR_THROW_UNLESS(vocabulary.is_array() && vocabulary.size() >= kReserved.size(),
                     "a vocabulary is an array of at least ", kReserved.size(), " words");
  WordTokenizer t;
  for (size_t i = 0; i < vocabulary.size(); ++i) {
    TEVIR_THROW_UNLESS(vocabulary[i].is_string(), "vocabulary[", i, "] is not a string");
    const std::string w = vocabulary[i].get<std::string>();
    TEVIR_THROW_UNLESS(i >= kReserved.size() || w == kReserved[i], "vocabulary[", i, "] must be ",
                       kReserved[i], ", got '", w, "'");
    TEVIR_THROW_UNLESS(t.ids_.emplace(w, static_cast<int>(i)).second, "word '", w,
                       "' appears twice in the vocabulary");
    t.words_.push_back(w);
  }
  return t;
}

std::vector<int> WordTokenizer::Encode(const std::string& text, int length) const {
  TEVIR_THROW_UNLESS(length >= 2, "token length must be >= 2 (<bos> and <eos>), got ", length);
  std::vector<int> out = {kBos};
  for (const std::string& w : Words(text)) {
    if (static_cast<int>(out.size()) == length - 1) break;  // keep room for <eos>
    auto it = ids_.find(w);
    out.push_back(it == ids_.end() ? kUnk : it->second);
  }
  out.push_back(kEos);
  out.resize(static_cast<size_t>(length), kPad);
  return out;
}

nlohmann::json WordTokenizer::ToJson() const { return words_; }

}  // namespace tevir
