#include "reward_server/model/text_encoder.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <filesystem>

#include "base/check.h"

namespace tevir {
namespace {

constexpr int64_t kCheckpointMagic = 0x7465766972545831;  // "tevirTX1"

struct TextNet : torch::nn::Module {
  TextNet(int vocabulary, const TextEncoderConfig& c)
      : words(torch::nn::EmbeddingOptions(vocabulary, c.word_dim).padding_idx(0)),
        mlp(torch::nn::Linear(c.word_dim, c.hidden), torch::nn::SiLU(),
            torch::nn::Linear(c.hidden, c.dim)),
        head(c.dim, c.classes) {
    register_module("words", words);
    register_module("mlp", mlp);
    register_module("head", head);
  }
  // ids: B×L → B×dim unit-length embeddings (mean over non-pad tokens).
  torch::Tensor Embed(const torch::Tensor& ids) {
    auto mask = (ids != WordTokenizer::kPad).to(torch::kFloat32).unsqueeze(2);
    auto mean = (words->forward(ids) * mask).sum(1) / mask.sum(1).clamp_min(1.0);
    return torch::nn::functional::normalize(mlp->forward(mean),
                                            torch::nn::functional::NormalizeFuncOptions().dim(1));
  }
  torch::nn::Embedding words;
  torch::nn::Sequential mlp;
  torch::nn::Linear head;
};

}  // namespace

void TextEncoderConfig::Validate() const {
  TEVIR_THROW_UNLESS(max_tokens >= 2 && word_dim >= 1 && hidden >= 1 && dim >= 1 && classes >= 1,
                     "text encoder sizes must be positive (max_tokens >= 2)");
  TEVIR_THROW_UNLESS(word_dropout >= 0 && word_dropout < 1 && learning_rate > 0,
                     "bad word_dropout or learning_rate");
}

struct LearnedTextEncoder::Impl {
  Impl(int vocabulary, const TextEncoderConfig& c)
      : net(std::make_shared<TextNet>(vocabulary, c)),
        optimizer(net->parameters(), torch::optim::AdamOptions(c.learning_rate)) {}
  torch::Tensor Ids(const WordTokenizer& tokenizer, const std::vector<std::string>& texts,
                    int length) const {
    auto ids = torch::empty({static_cast<int64_t>(texts.size()), length}, torch::kInt64);
    for (size_t i = 0; i < texts.size(); ++i) {
      const std::vector<int> row = tokenizer.Encode(texts[i], length);
      for (int j = 0; j < length; ++j) ids[static_cast<int64_t>(i)][j] = row[j];
    }
    return ids;
  }
  std::shared_ptr<TextNet> net;
  torch::optim::Adam optimizer;
};

LearnedTextEncoder::LearnedTextEncoder(WordTokenizer tokenizer, const TextEncoderConfig& config,
                                       uint64_t seed)
    : tokenizer_(std::move(tokenizer)), config_(config) {
  config_.Validate();
  torch::manual_seed(seed);
  impl_ = std::make_unique<Impl>(tokenizer_.size(), config_);
}

LearnedTextEncoder::~LearnedTextEncoder() = default;
LearnedTextEncoder::LearnedTextEncoder(LearnedTextEncoder&&) noexcept = default;
LearnedTextEncoder& LearnedTextEncoder::operator=(LearnedTextEncoder&&) noexcept = default;

std::string LearnedTextEncoder::id() const {
  return "bow-mlp-v" + std::to_string(tokenizer_.size()) + "-d" + std::to_string(config_.dim);
}

std::vector<float> LearnedTextEncoder::Embed(const std::string& text) const {
  torch::NoGradGuard no_grad;
  auto e = impl_->net->Embed(impl_->Ids(tokenizer_, {text}, config_.max_tokens)).contiguous();
  return std::vector<float>(e.data_ptr<float>(), e.data_ptr<float>() + e.numel());
}

int LearnedTextEncoder::Classify(const std::string& text) const {
  torch::NoGradGuard no_grad;
  auto e = impl_->net->Embed(impl_->Ids(tokenizer_, {text}, config_.max_tokens));
  return static_cast<int>(impl_->net->head->forward(e).argmax(1).item<int64_t>());
}

double LearnedTextEncoder::TrainStep(const std::vector<std::string>& texts,
                                     const std::vector<int>& labels, uint64_t seed) {
  TEVIR_THROW_UNLESS(!texts.empty() && texts.size() == labels.size(),
                     "text encoder training needs as many labels as texts");
  for (int label : labels) {
    TEVIR_THROW_UNLESS(label >= 0 && label < config_.classes, "label ", label, " outside [0, ",
                       config_.classes, ")");
  }
  auto gen = at::detail::createCPUGenerator(seed);
  auto ids = impl_->Ids(tokenizer_, texts, config_.max_tokens);
  // Word dropout: real words (not <bos>/<eos>/<pad>) become <unk>.
  auto drop = (torch::rand(ids.sizes(), gen, torch::kFloat32) < config_.word_dropout) &
              (ids > WordTokenizer::kEos);
  ids = torch::where(drop, torch::full_like(ids, WordTokenizer::kUnk), ids);
  auto target = torch::tensor(std::vector<int64_t>(labels.begin(), labels.end()), torch::kInt64);
  auto loss = torch::nn::functional::cross_entropy(
      impl_->net->head->forward(impl_->net->Embed(ids) * 8.0), target);
  impl_->optimizer.zero_grad();
  loss.backward();
  impl_->optimizer.step();
  return loss.item<double>();
}

void LearnedTextEncoder::Save(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  impl_->net->save(archive);
  archive.write("tevir_magic", torch::tensor({kCheckpointMagic}, torch::kInt64));
  archive.write("sizes", torch::tensor({int64_t{tokenizer_.size()}, int64_t{config_.max_tokens},
                                        int64_t{config_.word_dim}, int64_t{config_.hidden},
                                        int64_t{config_.dim}, int64_t{config_.classes}},
                                       torch::kInt64));
  try {
    archive.save_to(path);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot write text encoder '", path,
                       "': ", e.what_without_backtrace());
  }
}

LearnedTextEncoder LearnedTextEncoder::Load(const std::string& path, WordTokenizer tokenizer,
                                            const TextEncoderConfig& config) {
  TEVIR_THROW_UNLESS(std::filesystem::exists(path), "text encoder '", path, "' does not exist");
  torch::serialize::InputArchive archive;
  torch::Tensor magic, sizes;
  try {
    archive.load_from(path);
    archive.read("tevir_magic", magic);
    archive.read("sizes", sizes);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "' is not a tevir text encoder: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kCheckpointMagic, "'", path,
                     "' is not a tevir text encoder (wrong magic)");
  TEVIR_THROW_UNLESS(sizes.numel() == 6, "'", path, "' has a malformed size record");
  const std::vector<int64_t> expected = {tokenizer.size(), config.max_tokens, config.word_dim,
                                         config.hidden,    config.dim,        config.classes};
  const char* names[] = {"vocabulary", "max_tokens", "word_dim", "hidden", "dim", "classes"};
  for (size_t i = 0; i < expected.size(); ++i) {
    const int64_t got = sizes[static_cast<int64_t>(i)].item<int64_t>();
    TEVIR_THROW_UNLESS(got == expected[i], "'", path, "': ", names[i], " is ", got,
                       ", the manifest says ", expected[i]);
  }
  LearnedTextEncoder model(std::move(tokenizer), config, 0);
  try {
    model.impl_->net->load(archive);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "': weights do not fit the recorded sizes: ", e.what_without_backtrace());
  }
  return model;
}

}  // namespace tevir
