#include "reward_server/model/rnd.h"

#include <torch/torch.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "base/check.h"

namespace tevir {
namespace {

constexpr int64_t kMagic = 0x7465766972524e31;  // "tevirRN1"

torch::nn::Sequential Mlp(const RndConfig& c, int layers) {
  torch::nn::Sequential net;
  int in = c.input_dim;
  for (int i = 0; i + 1 < layers; ++i) {
    net->push_back(torch::nn::Linear(in, c.hidden));
    net->push_back(torch::nn::ReLU());
    in = c.hidden;
  }
  net->push_back(torch::nn::Linear(in, c.output_dim));
  return net;
}

struct RndNet : torch::nn::Module {
  explicit RndNet(const RndConfig& c)
      : target(register_module("target", Mlp(c, 2))),
        predictor(register_module("predictor", Mlp(c, 3))) {
    for (auto& p : target->parameters()) p.set_requires_grad(false);
    stats = register_buffer("stats", torch::zeros({3}, torch::kFloat64));  // count, mean, M2
  }
  torch::nn::Sequential target;
  torch::nn::Sequential predictor;
  torch::Tensor stats;
};

}  // namespace

void RndConfig::Validate() const {
  TEVIR_THROW_UNLESS(input_dim >= 1 && hidden >= 1 && output_dim >= 1,
                     "RND sizes must be positive (input_dim ", input_dim, ")");
  TEVIR_THROW_UNLESS(std::isfinite(learning_rate) && learning_rate > 0,
                     "RND learning_rate must be > 0");
}

struct RndExploration::Impl {
  explicit Impl(const RndConfig& c)
      : net(std::make_shared<RndNet>(c)),
        optimizer(net->predictor->parameters(), torch::optim::AdamOptions(c.learning_rate)) {}

  torch::Tensor Input(const MultiViewLatent& z, int dim) const {
    int64_t n = 0;
    for (const Eigen::VectorXf& v : z) n += v.size();
    TEVIR_THROW_UNLESS(n == dim, "RND takes latents of ", dim, " floats in all, got ", n);
    auto x = torch::empty({1, dim});
    float* p = x.data_ptr<float>();
    for (const Eigen::VectorXf& v : z) {
      std::memcpy(p, v.data(), sizeof(float) * static_cast<size_t>(v.size()));
      p += v.size();
    }
    return x;
  }

  mutable std::mutex mutex;
  std::shared_ptr<RndNet> net;
  torch::optim::Adam optimizer;
  int64_t updates = 0;
};

RndExploration::RndExploration(const RndConfig& config) : config_(config) {
  config_.Validate();
  static std::mutex seed_mutex;  // the initialisation draws from libtorch's global generator
  std::lock_guard<std::mutex> lock(seed_mutex);
  torch::manual_seed(config_.seed);
  impl_ = std::make_unique<Impl>(config_);
}

RndExploration::~RndExploration() = default;

double RndExploration::Error(const MultiViewLatent& z) const {
  torch::NoGradGuard no_grad;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  auto x = impl_->Input(z, config_.input_dim);
  return torch::mse_loss(impl_->net->predictor->forward(x), impl_->net->target->forward(x))
      .item<double>();
}

double RndExploration::Novelty(const MultiViewLatent& z) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  RndNet& net = *impl_->net;
  auto x = impl_->Input(z, config_.input_dim);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    target = net.target->forward(x);
  }
  auto loss = torch::mse_loss(net.predictor->forward(x), target);
  const double error = loss.item<double>();
  // Welford's running mean and variance of the errors, then the normalised novelty.
  double* s = net.stats.data_ptr<double>();
  s[0] += 1.0;
  const double delta = error - s[1];
  s[1] += delta / s[0];
  s[2] += delta * (error - s[1]);
  const double std = s[0] >= 2.0 ? std::sqrt(s[2] / (s[0] - 1.0)) : 0.0;
  double novelty = std > 1e-12 ? error / std : 1.0;
  if (!std::isfinite(novelty) || novelty < 0) novelty = 0.0;
  // One online step of the predictor on this latent.
  impl_->optimizer.zero_grad();
  loss.backward();
  impl_->optimizer.step();
  ++impl_->updates;
  return novelty;
}

int64_t RndExploration::updates() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->updates;
}

void RndExploration::Save(const std::string& path) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  torch::serialize::OutputArchive archive, optimizer;
  impl_->net->save(archive);
  impl_->optimizer.save(optimizer);
  archive.write("optimizer", optimizer);
  archive.write("tevir_magic", torch::tensor({kMagic}, torch::kInt64));
  archive.write("sizes", torch::tensor({int64_t{config_.input_dim}, int64_t{config_.hidden},
                                        int64_t{config_.output_dim},
                                        static_cast<int64_t>(config_.seed), impl_->updates},
                                       torch::kInt64));
  archive.write("learning_rate", torch::tensor({config_.learning_rate}, torch::kFloat64));
  const std::string tmp = path + ".tmp";
  try {
    archive.save_to(tmp);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot write RND state '", path, "': ", e.what_without_backtrace());
  }
  std::filesystem::rename(tmp, path);
}

std::unique_ptr<RndExploration> RndExploration::Load(const std::string& path) {
  TEVIR_THROW_UNLESS(std::filesystem::exists(path), "RND state '", path, "' does not exist");
  torch::serialize::InputArchive archive, optimizer;
  torch::Tensor magic, sizes, lr;
  try {
    archive.load_from(path);
    archive.read("tevir_magic", magic);
    archive.read("sizes", sizes);
    archive.read("learning_rate", lr);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "' is not a tevir RND state: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kMagic && sizes.numel() == 5 &&
                         lr.numel() == 1,
                     "'", path, "' is not a tevir RND state (wrong magic or sizes)");
  RndConfig c;
  c.input_dim = static_cast<int>(sizes[0].item<int64_t>());
  c.hidden = static_cast<int>(sizes[1].item<int64_t>());
  c.output_dim = static_cast<int>(sizes[2].item<int64_t>());
  c.seed = static_cast<uint64_t>(sizes[3].item<int64_t>());
  c.learning_rate = lr.item<double>();
  auto rnd = std::make_unique<RndExploration>(c);
  try {
    rnd->impl_->net->load(archive);
    archive.read("optimizer", optimizer);
    rnd->impl_->optimizer.load(optimizer);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "': state does not fit its sizes: ", e.what_without_backtrace());
  }
  rnd->impl_->updates = sizes[4].item<int64_t>();
  return rnd;
}

}  // namespace tevir
