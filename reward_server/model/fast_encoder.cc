#include "reward_server/model/fast_encoder.h"

#include <torch/torch.h>

#include <cstring>
#include <filesystem>

#include "base/check.h"
#include "reward_server/model/torch_images.h"
#include "reward_server/model/torch_util.h"

namespace tevir {
namespace {

using torch_images::ToFlat;
using torch_images::ToTensor;
using torch_images::ToVectors;

constexpr int64_t kCheckpointMagic = 0x7465766972464531;  // "tevirFE1"

struct FastNet : torch::nn::Module {
  explicit FastNet(const FastEncoderConfig& c) {
    layers = register_module("layers", torch::nn::Sequential());
    int in = 3;
    for (int i = 0; i < c.downsamples; ++i) {
      layers->push_back(
          torch::nn::Conv2d(torch::nn::Conv2dOptions(in, c.channels, 4).stride(2).padding(1)));
      layers->push_back(torch::nn::ReLU());
      in = c.channels;
    }
    layers->push_back(
        torch::nn::Conv2d(torch::nn::Conv2dOptions(c.channels, c.channels, 3).padding(1)));
    layers->push_back(torch::nn::ReLU());
    layers->push_back(
        torch::nn::Conv2d(torch::nn::Conv2dOptions(c.channels, c.latent_channels, 1)));
  }
  torch::nn::Sequential layers{nullptr};
};

}  // namespace

double FastEncoderConfig::Flops() const {
  const double c = channels;
  double side = image_size;
  double f = 0.0;
  double in = 3;
  for (int i = 0; i < downsamples; ++i) {
    side /= 2;
    f += 2.0 * side * side * c * in * 16;
    in = c;
  }
  f += 2.0 * side * side * c * c * 9;
  return f + 2.0 * side * side * latent_channels * c;
}

void FastEncoderConfig::Validate() const {
  TEVIR_THROW_UNLESS(image_size >= 8 && image_size <= 1024,
                     "fast encoder: image_size must be in "
                     "[8, 1024], got ",
                     image_size);
  TEVIR_THROW_UNLESS(downsamples >= 1 && (image_size >> downsamples) >= 1 &&
                         ((image_size >> downsamples) << downsamples) == image_size,
                     "fast encoder: image_size ", image_size, " is not divisible by 2^",
                     downsamples);
  TEVIR_THROW_UNLESS(channels >= 1 && latent_channels >= 1,
                     "fast encoder: channels and latent_channels must be >= 1");
  TEVIR_THROW_UNLESS(learning_rate > 0, "fast encoder: learning_rate must be > 0");
}

FastEncoderConfig FastEncoderConfig::For(const VqConfig& teacher, int channels) {
  FastEncoderConfig c;
  c.image_size = teacher.image_size;
  c.latent_channels = teacher.latent_channels;
  c.downsamples = teacher.downsamples;
  c.channels = channels;
  return c;
}

struct FastEncoder::Impl {
  explicit Impl(const FastEncoderConfig& c)
      : net(std::make_shared<FastNet>(c)),
        optimizer(net->parameters(), torch::optim::AdamOptions(c.learning_rate)) {}
  std::shared_ptr<FastNet> net;
  torch::optim::Adam optimizer;
};

FastEncoder::FastEncoder(const FastEncoderConfig& config, uint64_t seed) : config_(config) {
  config_.Validate();
  torch::manual_seed(seed);  // libtorch's generator is global: the seed makes the init reproducible
  impl_ = std::make_unique<Impl>(config_);
}

FastEncoder::~FastEncoder() = default;
FastEncoder::FastEncoder(FastEncoder&&) noexcept = default;
FastEncoder& FastEncoder::operator=(FastEncoder&&) noexcept = default;

int64_t FastEncoder::parameter_count() const { return torch_util::ParameterCount(*impl_->net); }

std::vector<Eigen::VectorXf> FastEncoder::EncodeContinuous(
    const std::vector<const RgbImage*>& images) const {
  torch::NoGradGuard no_grad;
  return ToVectors(ToFlat(impl_->net->layers->forward(ToTensor(images, config_.image_size))));
}

std::vector<Eigen::VectorXf> FastEncoder::Encode(const std::vector<const RgbImage*>& images,
                                                 const VqAutoencoder& teacher) const {
  return teacher.Snap(EncodeContinuous(images));
}

double FastEncoder::DistillStep(const std::vector<const RgbImage*>& batch,
                                const VqAutoencoder& teacher) {
  const VqConfig& t = teacher.config();
  TEVIR_THROW_UNLESS(
      t.image_size == config_.image_size && t.latent_channels == config_.latent_channels &&
          t.downsamples == config_.downsamples,
      "the teacher's sizes (", t.image_size, " px, D ", t.latent_channels, ", ", t.downsamples,
      " downsamples) differ from the fast encoder's (", config_.image_size, " px, D ",
      config_.latent_channels, ", ", config_.downsamples, ")");
  const std::vector<Eigen::VectorXf> target = teacher.EncodeContinuous(batch);
  auto y = torch::empty({static_cast<int64_t>(target.size()), config_.latent_dim()});
  for (size_t i = 0; i < target.size(); ++i) {
    std::memcpy(y[static_cast<int64_t>(i)].data_ptr<float>(), target[i].data(),
                sizeof(float) * static_cast<size_t>(config_.latent_dim()));
  }
  auto z = ToFlat(impl_->net->layers->forward(ToTensor(batch, config_.image_size)));
  auto loss = torch::mse_loss(z, y);
  impl_->optimizer.zero_grad();
  loss.backward();
  impl_->optimizer.step();
  return loss.item<double>();
}

void FastEncoder::Save(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  impl_->net->save(archive);
  archive.write("tevir_magic", torch::tensor({kCheckpointMagic}, torch::kInt64));
  archive.write("config", torch::tensor({static_cast<int64_t>(config_.image_size),
                                         static_cast<int64_t>(config_.channels),
                                         static_cast<int64_t>(config_.latent_channels),
                                         static_cast<int64_t>(config_.downsamples)},
                                        torch::kInt64));
  archive.write("learning_rate", torch::tensor({config_.learning_rate}, torch::kFloat64));
  try {
    archive.save_to(path);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot write fast encoder '", path,
                       "': ", e.what_without_backtrace());
  }
}

FastEncoder FastEncoder::Load(const std::string& path) {
  TEVIR_THROW_UNLESS(std::filesystem::exists(path), "fast encoder '", path, "' does not exist");
  torch::serialize::InputArchive archive;
  torch::Tensor magic, sizes, lr;
  try {
    archive.load_from(path);
    archive.read("tevir_magic", magic);
    archive.read("config", sizes);
    archive.read("learning_rate", lr);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "' is not a tevir fast encoder: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kCheckpointMagic, "'", path,
                     "' is not a tevir fast encoder (wrong magic)");
  TEVIR_THROW_UNLESS(sizes.numel() == 4 && lr.numel() == 1, "'", path,
                     "' has a malformed config record");
  FastEncoderConfig c;
  c.image_size = static_cast<int>(sizes[0].item<int64_t>());
  c.channels = static_cast<int>(sizes[1].item<int64_t>());
  c.latent_channels = static_cast<int>(sizes[2].item<int64_t>());
  c.downsamples = static_cast<int>(sizes[3].item<int64_t>());
  c.learning_rate = lr[0].item<double>();
  FastEncoder model(c, 0);
  try {
    model.impl_->net->load(archive);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "': weights do not fit the recorded sizes: ", e.what_without_backtrace());
  }
  return model;
}

void FastEncoder::SaveOptimizer(const std::string& path) const {
  torch_util::SaveOptimizer(impl_->optimizer, path);
}

void FastEncoder::LoadOptimizer(const std::string& path) {
  torch_util::LoadOptimizer(impl_->optimizer, path);
}

}  // namespace tevir
