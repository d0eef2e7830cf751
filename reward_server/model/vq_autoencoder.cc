#include "reward_server/model/vq_autoencoder.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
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

constexpr int64_t kCheckpointMagic = 0x7465766972565131;  // "tevirVQ1"

struct VqNet : torch::nn::Module {
  explicit VqNet(const VqConfig& c) : config(c) {
    encoder = register_module("encoder", torch::nn::Sequential());
    encoder->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(3, c.channels, 3).padding(1)));
    encoder->push_back(torch::nn::ReLU());
    for (int i = 0; i < c.downsamples; ++i) {
      encoder->push_back(torch::nn::Conv2d(
          torch::nn::Conv2dOptions(c.channels, c.channels, 4).stride(2).padding(1)));
      encoder->push_back(torch::nn::ReLU());
    }
    encoder->push_back(
        torch::nn::Conv2d(torch::nn::Conv2dOptions(c.channels, c.latent_channels, 1)));
    codebook = register_parameter(
        "codebook", torch::randn({c.codebook_size, c.latent_channels}) * (1.0 / c.codebook_size));
    usage = register_buffer("usage", torch::zeros({c.codebook_size}));
    trained_steps = register_buffer("trained_steps", torch::zeros({1}, torch::kInt64));
    decoder = register_module("decoder", torch::nn::Sequential());
    decoder->push_back(
        torch::nn::Conv2d(torch::nn::Conv2dOptions(c.latent_channels, c.channels, 3).padding(1)));
    decoder->push_back(torch::nn::ReLU());
    for (int i = 0; i < c.downsamples; ++i) {
      decoder->push_back(torch::nn::ConvTranspose2d(
          torch::nn::ConvTranspose2dOptions(c.channels, c.channels, 4).stride(2).padding(1)));
      decoder->push_back(torch::nn::ReLU());
    }
    decoder->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(c.channels, 3, 3).padding(1)));
  }

  // Nearest codebook vectors of z_e (N×D×g×g): returns (z_q with the straight-through
  // gradient, the selected codes e).
  // Index of the nearest codebook vector of every cell of z_e (N×D×g×g), cell-major.
  torch::Tensor Nearest(const torch::Tensor& z_e) const {
    auto flat = z_e.permute({0, 2, 3, 1}).reshape({-1, config.latent_channels});
    auto distances = flat.pow(2).sum(1, true) - 2 * flat.matmul(codebook.t()) +
                     codebook.pow(2).sum(1).unsqueeze(0);
    return distances.argmin(1);
  }

  std::pair<torch::Tensor, torch::Tensor> Quantize(const torch::Tensor& z_e) const {
    const auto n = z_e.size(0);
    const auto g = z_e.size(2);
    auto e = codebook.index_select(0, Nearest(z_e))
                 .reshape({n, g, g, config.latent_channels})
                 .permute({0, 3, 1, 2});
    return {z_e + (e - z_e).detach(), e};
  }

  torch::Tensor Decode(const torch::Tensor& z_q) { return torch::sigmoid(decoder->forward(z_q)); }

  VqConfig config;
  torch::nn::Sequential encoder{nullptr};
  torch::nn::Sequential decoder{nullptr};
  torch::Tensor codebook;
  torch::Tensor usage;          // how often each code was picked since the last restart
  torch::Tensor trained_steps;  // TrainStep calls so far
};

// Codes the encoder never picks are wasted. The first step initialises the codebook from the
// batch's encoder outputs; every kRestartEvery steps, codes unused since the last check are
// moved to random encoder outputs of the batch (drawn from a generator seeded by the step, so
// resuming from a checkpoint repeats the same draws).
constexpr int64_t kRestartEvery = 50;

void RestartCodes(VqNet& net, const torch::Tensor& z_e, const torch::Tensor& index) {
  torch::NoGradGuard no_grad;
  const int64_t step = net.trained_steps.item<int64_t>();
  auto flat = z_e.permute({0, 2, 3, 1}).reshape({-1, net.config.latent_channels});
  auto gen = at::detail::createCPUGenerator(static_cast<uint64_t>(step) + 1);
  const int64_t k = net.config.codebook_size;
  if (step == 0) {
    auto pick = torch::randint(0, flat.size(0), {k}, gen, torch::kInt64);
    net.codebook.copy_(flat.index_select(0, pick));
  } else {
    net.usage.add_(torch::bincount(index, {}, k).to(torch::kFloat32));
    if (step % kRestartEvery == 0) {
      auto dead = (net.usage == 0).nonzero().squeeze(1);
      if (dead.numel() > 0) {
        auto pick = torch::randint(0, flat.size(0), {dead.numel()}, gen, torch::kInt64);
        net.codebook.index_copy_(0, dead, flat.index_select(0, pick));
      }
      net.usage.zero_();
    }
  }
  net.trained_steps.add_(1);
}

// Cell-major latents (latent_dim() floats each) → N×D×g×g; throws for a wrong size.
torch::Tensor ToGrid(const std::vector<Eigen::VectorXf>& latents, const VqConfig& c) {
  const int g = c.grid();
  auto z = torch::empty({static_cast<int64_t>(latents.size()), c.latent_dim()});
  for (size_t i = 0; i < latents.size(); ++i) {
    TEVIR_THROW_UNLESS(latents[i].size() == c.latent_dim(), "latent ", i, " has ",
                       latents[i].size(), " values, expected ", c.latent_dim());
    std::memcpy(z[static_cast<int64_t>(i)].data_ptr<float>(), latents[i].data(),
                sizeof(float) * static_cast<size_t>(c.latent_dim()));
  }
  return z.reshape({-1, g, g, c.latent_channels}).permute({0, 3, 1, 2});
}

}  // namespace

double VqConfig::EncoderFlops() const {
  // VqNet: conv 3→C 3×3 at full size, `downsamples` convs C→C 4×4 stride 2, conv C→D 1×1.
  const double c = channels;
  double side = image_size;
  double f = 2.0 * side * side * c * 3 * 9;
  for (int i = 0; i < downsamples; ++i) {
    side /= 2;
    f += 2.0 * side * side * c * c * 16;
  }
  return f + 2.0 * side * side * latent_channels * c;
}

double VqConfig::DecoderFlops() const {
  // VqNet: conv D→C 3×3 at the grid, `downsamples` transposed convs C→C 4×4 stride 2, conv
  // C→3 3×3 at full size.
  const double c = channels;
  double side = grid();
  double f = 2.0 * side * side * c * latent_channels * 9;
  for (int i = 0; i < downsamples; ++i) {
    side *= 2;
    f += 2.0 * side * side * c * c * 16 / 4;  // each output sees a quarter of the 4×4 kernel
  }
  return f + 2.0 * side * side * 3 * c * 9;
}

void VqConfig::Validate() const {
  TEVIR_THROW_UNLESS(image_size >= 8 && image_size <= 1024, "image_size must be in [8, 1024]");
  TEVIR_THROW_UNLESS(downsamples >= 1 && (image_size >> downsamples) >= 1 &&
                         ((image_size >> downsamples) << downsamples) == image_size,
                     "image_size ", image_size, " is not divisible by 2^", downsamples);
  TEVIR_THROW_UNLESS(channels >= 1 && latent_channels >= 1 && codebook_size >= 2,
                     "channels, latent_channels must be >= 1 and codebook_size >= 2");
  TEVIR_THROW_UNLESS(commitment >= 0 && learning_rate > 0, "bad commitment or learning rate");
}

struct VqAutoencoder::Impl {
  explicit Impl(const VqConfig& c)
      : net(std::make_shared<VqNet>(c)),
        optimizer(net->parameters(), torch::optim::AdamOptions(c.learning_rate)) {}
  std::shared_ptr<VqNet> net;
  torch::optim::Adam optimizer;
};

VqAutoencoder::VqAutoencoder(const VqConfig& config, uint64_t seed) : config_(config) {
  config_.Validate();
  torch::manual_seed(seed);  // libtorch's generator is global: the seed makes the init reproducible
  impl_ = std::make_unique<Impl>(config_);
}

VqAutoencoder::~VqAutoencoder() = default;
VqAutoencoder::VqAutoencoder(VqAutoencoder&&) noexcept = default;
VqAutoencoder& VqAutoencoder::operator=(VqAutoencoder&&) noexcept = default;

int64_t VqAutoencoder::parameter_count() const { return torch_util::ParameterCount(*impl_->net); }

std::vector<Eigen::VectorXf> VqAutoencoder::Encode(
    const std::vector<const RgbImage*>& images) const {
  torch::NoGradGuard no_grad;
  auto x = ToTensor(images, config_.image_size);
  return ToVectors(ToFlat(impl_->net->Quantize(impl_->net->encoder->forward(x)).second));
}

std::vector<Eigen::VectorXf> VqAutoencoder::EncodeContinuous(
    const std::vector<const RgbImage*>& images) const {
  torch::NoGradGuard no_grad;
  return ToVectors(ToFlat(impl_->net->encoder->forward(ToTensor(images, config_.image_size))));
}

std::vector<RgbImage> VqAutoencoder::Decode(const std::vector<Eigen::VectorXf>& latents) const {
  TEVIR_THROW_UNLESS(!latents.empty(), "no latents");
  torch::NoGradGuard no_grad;
  auto z = ToGrid(latents, config_);
  auto pixels = impl_->net->Decode(z)
                    .mul(255.0)
                    .round()
                    .clamp(0, 255)
                    .to(torch::kUInt8)
                    .permute({0, 2, 3, 1})
                    .contiguous();
  std::vector<RgbImage> out;
  for (int64_t i = 0; i < pixels.size(0); ++i) {
    RgbImage im(config_.image_size, config_.image_size);
    std::memcpy(im.pixels.data(), pixels[i].data_ptr<uint8_t>(), im.pixels.size());
    out.push_back(std::move(im));
  }
  return out;
}

VqLosses VqAutoencoder::TrainStep(const std::vector<const RgbImage*>& batch,
                                  const std::vector<const RgbImage*>& reference,
                                  double moving_weight, const std::vector<LatentPair>& pairs,
                                  double pair_weight) {
  TEVIR_THROW_UNLESS(std::isfinite(moving_weight) && moving_weight >= 0,
                     "moving_weight must be finite and >= 0, got ", moving_weight);
  TEVIR_THROW_UNLESS(std::isfinite(pair_weight) && pair_weight >= 0,
                     "pair_weight must be finite and >= 0, got ", pair_weight);
  TEVIR_THROW_UNLESS(pair_weight == 0 || !pairs.empty(), "pair_weight ", pair_weight,
                     " needs at least one pair");
  for (const LatentPair& p : pairs) {
    TEVIR_THROW_UNLESS(p.a >= 0 && p.b >= 0 && static_cast<size_t>(p.a) < batch.size() &&
                           static_cast<size_t>(p.b) < batch.size() && std::isfinite(p.target),
                       "pair (", p.a, ", ", p.b, ", ", p.target, ") is outside the batch of ",
                       batch.size(), " images or has no finite target");
  }
  TEVIR_THROW_UNLESS(moving_weight == 0 || reference.size() == batch.size(), "moving_weight ",
                     moving_weight, " needs one reference image per batch image (", batch.size(),
                     "), got ", reference.size());
  VqNet& net = *impl_->net;
  auto x = ToTensor(batch, config_.image_size);
  auto z_e = net.encoder->forward(x);
  RestartCodes(net, z_e.detach(), net.Nearest(z_e.detach()));
  auto [z_q, e] = net.Quantize(z_e);
  auto decoded = net.Decode(z_q);
  auto reconstruction = torch::mse_loss(decoded, x);
  auto weighted = reconstruction;
  if (moving_weight > 0) {
    auto ref = ToTensor(reference, config_.image_size);
    auto moving =
        ((x - ref).abs().amax(1, /*keepdim=*/true) > kMovingThreshold).to(torch::kFloat32);
    auto w = 1.0 + moving_weight * moving;  // [B, 1, S, S], broadcast over channels
    weighted = (w * (decoded - x).pow(2)).sum() / (w.sum() * x.size(1));
  }
  auto codebook = torch::mse_loss(e, z_e.detach());
  auto commitment = torch::mse_loss(z_e, e.detach());
  auto total = weighted + codebook + config_.commitment * commitment;
  double pair_loss = 0.0;
  if (pair_weight > 0) {
    // The reward's cosine: quantised latents (straight-through, so the gradient reaches the
    // encoder) standardised per channel, here by the batch's statistics (not differentiated).
    const auto held = z_q.detach();
    const auto mean = held.mean({0, 2, 3}, /*keepdim=*/true);
    const auto std = held.std({0, 2, 3}, /*unbiased=*/false, /*keepdim=*/true).clamp_min(1e-6);
    auto z = ((z_q - mean) / std).flatten(1);
    z = z / z.norm(2, 1, /*keepdim=*/true).clamp_min(1e-8);
    std::vector<int64_t> ia, ib;
    std::vector<float> target;
    for (const LatentPair& p : pairs) {
      ia.push_back(p.a);
      ib.push_back(p.b);
      target.push_back(static_cast<float>(p.target));
    }
    const auto n = static_cast<int64_t>(pairs.size());
    const auto cos = (z.index_select(0, torch::tensor(ia, torch::kInt64)) *
                      z.index_select(0, torch::tensor(ib, torch::kInt64)))
                         .sum(1);
    const auto pair =
        (cos - torch::from_blob(target.data(), {n}, torch::kFloat32).clone()).pow(2).mean();
    total = total + pair_weight * pair;
    pair_loss = pair.item<double>();
  }
  impl_->optimizer.zero_grad();
  total.backward();
  impl_->optimizer.step();
  return VqLosses{reconstruction.item<double>(), codebook.item<double>(), commitment.item<double>(),
                  pair_loss, total.item<double>()};
}

void VqAutoencoder::Save(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  impl_->net->save(archive);
  archive.write("tevir_magic", torch::tensor({kCheckpointMagic}, torch::kInt64));
  archive.write("config", torch::tensor({static_cast<int64_t>(config_.image_size),
                                         static_cast<int64_t>(config_.channels),
                                         static_cast<int64_t>(config_.latent_channels),
                                         static_cast<int64_t>(config_.codebook_size),
                                         static_cast<int64_t>(config_.downsamples)},
                                        torch::kInt64));
  archive.write("loss_weights",
                torch::tensor({config_.commitment, config_.learning_rate}, torch::kFloat64));
  try {
    archive.save_to(path);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot write autoencoder checkpoint '", path,
                       "': ", e.what_without_backtrace());
  }
}

VqAutoencoder VqAutoencoder::Load(const std::string& path) {
  TEVIR_THROW_UNLESS(std::filesystem::exists(path), "autoencoder checkpoint '", path,
                     "' does not exist");
  torch::serialize::InputArchive archive;
  torch::Tensor magic;
  torch::Tensor sizes;
  torch::Tensor weights;
  try {
    archive.load_from(path);
    archive.read("tevir_magic", magic);
    archive.read("config", sizes);
    archive.read("loss_weights", weights);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "' is not a tevir autoencoder checkpoint: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kCheckpointMagic, "'", path,
                     "' is not a tevir autoencoder checkpoint (wrong magic)");
  TEVIR_THROW_UNLESS(sizes.numel() == 5 && weights.numel() == 2, "'", path,
                     "' has a malformed config record");
  VqConfig c;
  c.image_size = static_cast<int>(sizes[0].item<int64_t>());
  c.channels = static_cast<int>(sizes[1].item<int64_t>());
  c.latent_channels = static_cast<int>(sizes[2].item<int64_t>());
  c.codebook_size = static_cast<int>(sizes[3].item<int64_t>());
  c.downsamples = static_cast<int>(sizes[4].item<int64_t>());
  c.commitment = weights[0].item<double>();
  c.learning_rate = weights[1].item<double>();
  VqAutoencoder model(c, 0);
  try {
    model.impl_->net->load(archive);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "': weights do not fit the recorded sizes: ", e.what_without_backtrace());
  }
  return model;
}

void VqAutoencoder::SaveOptimizer(const std::string& path) const {
  torch_util::SaveOptimizer(impl_->optimizer, path);
}

void VqAutoencoder::LoadOptimizer(const std::string& path) {
  torch_util::LoadOptimizer(impl_->optimizer, path);
}

std::vector<Eigen::VectorXf> VqAutoencoder::Snap(
    const std::vector<Eigen::VectorXf>& latents) const {
  TEVIR_THROW_UNLESS(!latents.empty(), "no latents");
  torch::NoGradGuard no_grad;
  // The distances of VqNet::Nearest, term by term and in its order, ‖z‖² − 2 z·e + ‖e‖², with
  // torch's sums and matrix product; only their combination and the argmin run here, in one
  // pass over the distance matrix without materialising it three times (the server snaps every
  // observation of the fast encoder: torch's argmin over 256 codes took half of the snap's
  // ~110 µs an observation). The first minimum wins, as torch's argmin picks it, so the codes
  // are the same as Nearest's.
  const int64_t d = config_.latent_channels;
  const torch::Tensor flat = ToGrid(latents, config_).permute({0, 2, 3, 1}).reshape({-1, d});
  const torch::Tensor codebook = impl_->net->codebook.to(torch::kCPU).contiguous();
  const torch::Tensor z_norms = flat.pow(2).sum(1).contiguous();
  const torch::Tensor e_norms = codebook.pow(2).sum(1).contiguous();
  const torch::Tensor dots = flat.matmul(codebook.t()).contiguous();
  const int64_t rows = dots.size(0);
  const int64_t k = dots.size(1);
  const float* zn = z_norms.data_ptr<float>();
  const float* en = e_norms.data_ptr<float>();
  const float* dot = dots.data_ptr<float>();
  const float* code = codebook.data_ptr<float>();
  const int64_t cells = rows / static_cast<int64_t>(latents.size());
  std::vector<Eigen::VectorXf> out(latents.size(), Eigen::VectorXf(config_.latent_dim()));
  for (int64_t r = 0; r < rows; ++r) {
    const float* row = dot + r * k;
    int64_t best = 0;
    float best_distance = (zn[r] - 2.0f * row[0]) + en[0];
    for (int64_t j = 1; j < k; ++j) {
      const float distance = (zn[r] - 2.0f * row[j]) + en[j];
      if (distance < best_distance) {
        best_distance = distance;
        best = j;
      }
    }
    std::memcpy(out[static_cast<size_t>(r / cells)].data() + (r % cells) * d, code + best * d,
                sizeof(float) * static_cast<size_t>(d));
  }
  return out;
}

VqImageEncoder::VqImageEncoder(std::shared_ptr<const VqAutoencoder> model)
    : model_(std::move(model)) {
  TEVIR_THROW_UNLESS(model_ != nullptr, "VqImageEncoder needs a model");
}

std::string VqImageEncoder::id() const {
  const VqConfig& c = model_->config();
  return "vq-" + std::to_string(c.grid()) + "x" + std::to_string(c.grid()) + "x" +
         std::to_string(c.latent_channels) + "-k" + std::to_string(c.codebook_size);
}

Eigen::VectorXf VqImageEncoder::Encode(const RgbImage& image) const {
  return model_->Encode({&image})[0];
}

MultiViewLatent VqImageEncoder::EncodeViews(const std::vector<const RgbImage*>& views) const {
  return model_->Encode(views);  // one batch for all views
}

}  // namespace tevir
