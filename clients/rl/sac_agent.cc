#include "clients/rl/sac_agent.h"

#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "base/check.h"

namespace tevir::rl {
namespace {

constexpr int64_t kMagic = 0x7465766972534131;  // "tevirSA1"

torch::nn::Sequential Mlp(int in, int hidden, int layers, int out, bool layer_norm) {
  torch::nn::Sequential net;
  for (int i = 0; i < layers; ++i) {
    net->push_back(torch::nn::Linear(in, hidden));
    if (layer_norm) net->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden})));
    net->push_back(torch::nn::ReLU());
    in = hidden;
  }
  net->push_back(torch::nn::Linear(in, out));
  return net;
}

// Copies every parameter of `from` into `to` (the same architecture), scaled: to = (1 − τ) to
// + τ from; τ = 1 copies.
void Polyak(const torch::nn::Sequential& from, torch::nn::Sequential& to, double tau) {
  torch::NoGradGuard no_grad;
  auto src = from->parameters();
  auto dst = to->parameters();
  for (size_t i = 0; i < src.size(); ++i) {
    if (tau >= 1.0) {
      dst[i].copy_(src[i]);
    } else {
      dst[i].mul_(1.0 - tau).add_(src[i], tau);
    }
  }
}

void SaveModule(torch::serialize::OutputArchive& archive, const std::string& key,
                const torch::nn::Module& module) {
  torch::serialize::OutputArchive sub;
  module.save(sub);
  archive.write(key, sub);
}

void LoadModule(torch::serialize::InputArchive& archive, const std::string& key,
                torch::nn::Module& module) {
  torch::serialize::InputArchive sub;
  archive.read(key, sub);
  module.load(sub);
}

}  // namespace

struct SacAgent::Impl {
  Impl(const SacConfig& c, int n_state, int n_action)
      : device(c.device),
        actor(Mlp(n_state, c.hidden, c.layers, 2 * n_action, false)),
        q1(Mlp(n_state + n_action, c.hidden, c.layers, 1, c.critic_layer_norm)),
        q2(Mlp(n_state + n_action, c.hidden, c.layers, 1, c.critic_layer_norm)),
        q1_target(Mlp(n_state + n_action, c.hidden, c.layers, 1, c.critic_layer_norm)),
        q2_target(Mlp(n_state + n_action, c.hidden, c.layers, 1, c.critic_layer_norm)),
        log_alpha(torch::full({1}, std::log(c.init_alpha), torch::TensorOptions().device(device))
                      .set_requires_grad(true)),
        actor_optimizer(actor->parameters(), torch::optim::AdamOptions(c.actor_lr)),
        critic_optimizer(CriticParameters(), torch::optim::AdamOptions(c.critic_lr)),
        alpha_optimizer(std::vector<torch::Tensor>{log_alpha},
                        torch::optim::AdamOptions(c.alpha_lr)),
        target_entropy(std::isnan(c.target_entropy) ? -static_cast<double>(n_action)
                                                    : c.target_entropy),
        action_dim(n_action),
        log_std_min(c.log_std_min),
        log_std_max(c.log_std_max) {
    for (auto* m : {&actor, &q1, &q2, &q1_target, &q2_target}) (*m)->to(device);
    Polyak(q1, q1_target, 1.0);
    Polyak(q2, q2_target, 1.0);
    for (auto& p : q1_target->parameters()) p.set_requires_grad(false);
    for (auto& p : q2_target->parameters()) p.set_requires_grad(false);
  }

  std::vector<torch::Tensor> CriticParameters() const {
    std::vector<torch::Tensor> params = q1->parameters();
    for (const torch::Tensor& p : q2->parameters()) params.push_back(p);
    return params;
  }

  // A reparameterised sample of the squashed Gaussian and its log-probability (per row).
  std::pair<torch::Tensor, torch::Tensor> Sample(const torch::Tensor& state) {
    const torch::Tensor out = actor->forward(state);
    const torch::Tensor mean = out.slice(1, 0, action_dim);
    const torch::Tensor log_std =
        log_std_min + 0.5 * (log_std_max - log_std_min) *
                          (torch::tanh(out.slice(1, action_dim, 2 * action_dim)) + 1.0);
    const torch::Tensor eps = torch::randn_like(mean);
    const torch::Tensor u = mean + torch::exp(log_std) * eps;
    const torch::Tensor action = torch::tanh(u);
    // log N(u) − log |d tanh(u)/du|, with log(1 − tanh²u) = 2 (log 2 − u − softplus(−2u)).
    const torch::Tensor log_prob =
        (-0.5 * eps.pow(2) - log_std - 0.5 * std::log(2.0 * M_PI)).sum(1) -
        (2.0 * (std::log(2.0) - u - torch::nn::functional::softplus(-2.0 * u))).sum(1);
    return {action, log_prob};
  }

  torch::Tensor Q(torch::nn::Sequential& q, const torch::Tensor& s, const torch::Tensor& a) {
    return q->forward(torch::cat({s, a}, 1)).squeeze(1);
  }

  torch::Device device;
  torch::nn::Sequential actor, q1, q2, q1_target, q2_target;
  torch::Tensor log_alpha;
  torch::optim::Adam actor_optimizer;
  torch::optim::Adam critic_optimizer;
  torch::optim::Adam alpha_optimizer;
  double target_entropy;
  int action_dim;
  double log_std_min;
  double log_std_max;
  int64_t updates = 0;
};

SacAgent::SacAgent(const SacConfig& config, int state_dim, int action_dim)
    : config_(config), state_dim_(state_dim), action_dim_(action_dim) {
  config_.Validate();
  TEVIR_THROW_UNLESS(state_dim >= 1 && action_dim >= 1, "SAC needs state_dim and action_dim >= 1");
  torch::manual_seed(config_.seed);
  impl_ = std::make_unique<Impl>(config_, state_dim, action_dim);
}

SacAgent::~SacAgent() = default;

UpdateStats SacAgent::Update(const Batch& b) {
  const int n = b.size;
  TEVIR_THROW_UNLESS(n >= 1 && b.state.size() == static_cast<size_t>(n) * state_dim_ &&
                         b.next_state.size() == b.state.size() &&
                         b.action.size() == static_cast<size_t>(n) * action_dim_ &&
                         b.reward.size() == static_cast<size_t>(n) &&
                         b.discount.size() == static_cast<size_t>(n),
                     "SAC batch of ", n, " rows has inconsistent sizes");
  Impl& m = *impl_;
  auto tensor = [&](const std::vector<float>& v, int64_t cols) {
    torch::Tensor t = torch::from_blob(const_cast<float*>(v.data()), {n, cols}, torch::kFloat32);
    return t.to(m.device, /*non_blocking=*/false, /*copy=*/true);
  };
  const torch::Tensor s = tensor(b.state, state_dim_);
  const torch::Tensor a = tensor(b.action, action_dim_);
  const torch::Tensor r = tensor(b.reward, 1).squeeze(1);
  const torch::Tensor s2 = tensor(b.next_state, state_dim_);
  const torch::Tensor d = tensor(b.discount, 1).squeeze(1);
  UpdateStats stats;

  // Critics: soft Bellman targets from the target critics and the current policy.
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    auto [a2, logp2] = m.Sample(s2);
    const torch::Tensor q_next =
        torch::min(m.Q(m.q1_target, s2, a2), m.Q(m.q2_target, s2, a2)) - m.log_alpha.exp() * logp2;
    y = r + config_.gamma * d * q_next;
  }
  const torch::Tensor q1 = m.Q(m.q1, s, a);
  const torch::Tensor q2 = m.Q(m.q2, s, a);
  const torch::Tensor critic_loss = torch::mse_loss(q1, y) + torch::mse_loss(q2, y);
  m.critic_optimizer.zero_grad();
  critic_loss.backward();
  m.critic_optimizer.step();
  stats.critic_loss = critic_loss.item<double>();
  stats.q_mean = q1.mean().item<double>();

  // Actor and α.
  if (m.updates % config_.actor_update_every == 0) {
    auto [a_new, logp] = m.Sample(s);
    const torch::Tensor q_pi = torch::min(m.Q(m.q1, s, a_new), m.Q(m.q2, s, a_new));
    const torch::Tensor actor_loss = (m.log_alpha.exp().detach() * logp - q_pi).mean();
    m.actor_optimizer.zero_grad();
    actor_loss.backward();
    m.actor_optimizer.step();
    const torch::Tensor alpha_loss = -(m.log_alpha * (logp.detach() + m.target_entropy)).mean();
    m.alpha_optimizer.zero_grad();
    alpha_loss.backward();
    m.alpha_optimizer.step();
    stats.actor_loss = actor_loss.item<double>();
    stats.entropy = -logp.mean().item<double>();
  }
  // The actor's backward pass also left gradients on the critics; the next zero_grad clears
  // them before they are used.
  Polyak(m.q1, m.q1_target, config_.tau);
  Polyak(m.q2, m.q2_target, config_.tau);
  ++m.updates;
  stats.alpha = m.log_alpha.exp().item<double>();
  return stats;
}

PolicySnapshot SacAgent::Snapshot() const {
  torch::NoGradGuard no_grad;
  std::vector<PolicySnapshot::Layer> layers;
  for (const auto& child : impl_->actor->children()) {
    const auto* linear = child->as<torch::nn::Linear>();
    if (linear == nullptr) continue;
    const torch::Tensor w = linear->weight.detach().to(torch::kCPU).contiguous();
    const torch::Tensor bias = linear->bias.detach().to(torch::kCPU).contiguous();
    PolicySnapshot::Layer l;
    l.out = static_cast<int>(w.size(0));
    l.in = static_cast<int>(w.size(1));
    l.weight.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
    l.bias.assign(bias.data_ptr<float>(), bias.data_ptr<float>() + bias.numel());
    layers.push_back(std::move(l));
  }
  return PolicySnapshot(std::move(layers), action_dim_, config_.log_std_min, config_.log_std_max);
}

void SacAgent::Save(const std::string& path) const {
  const Impl& m = *impl_;
  torch::serialize::OutputArchive archive;
  archive.write("tevir_magic", torch::tensor({kMagic}, torch::kInt64));
  archive.write("sizes",
                torch::tensor({int64_t{state_dim_}, int64_t{action_dim_}, int64_t{config_.hidden},
                               int64_t{config_.layers}, int64_t{config_.critic_layer_norm}},
                              torch::kInt64));
  archive.write("updates", torch::tensor({m.updates}, torch::kInt64));
  archive.write("log_alpha", m.log_alpha.detach().to(torch::kCPU));
  SaveModule(archive, "actor", *m.actor);
  SaveModule(archive, "q1", *m.q1);
  SaveModule(archive, "q2", *m.q2);
  SaveModule(archive, "q1_target", *m.q1_target);
  SaveModule(archive, "q2_target", *m.q2_target);
  for (auto [key, opt] :
       {std::pair<const char*, const torch::optim::Adam*>{"actor_opt", &m.actor_optimizer},
        {"critic_opt", &m.critic_optimizer},
        {"alpha_opt", &m.alpha_optimizer}}) {
    torch::serialize::OutputArchive sub;
    opt->save(sub);
    archive.write(key, sub);
  }
  const std::string tmp = path + ".tmp";
  archive.save_to(tmp);
  std::filesystem::rename(tmp, path);
}

void SacAgent::Load(const std::string& path) {
  Impl& m = *impl_;
  torch::serialize::InputArchive archive;
  torch::Tensor magic, sizes, updates, log_alpha;
  try {
    archive.load_from(path, torch::kCPU);
    archive.read("tevir_magic", magic);
    archive.read("sizes", sizes);
    archive.read("updates", updates);
    archive.read("log_alpha", log_alpha);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path, "' is not a SAC checkpoint: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kMagic, "'", path,
                     "' is not a tevir SAC checkpoint");
  const std::vector<int64_t> expect = {state_dim_, action_dim_, config_.hidden, config_.layers,
                                       int64_t{config_.critic_layer_norm}};
  TEVIR_THROW_UNLESS(sizes.numel() == 5, "'", path, "' has no network sizes");
  for (int i = 0; i < 5; ++i) {
    TEVIR_THROW_UNLESS(sizes[i].item<int64_t>() == expect[i], "'", path,
                       "' holds networks of other sizes (state, action, hidden, layers, "
                       "layer norm: ",
                       sizes[0].item<int64_t>(), ", ", sizes[1].item<int64_t>(), ", ",
                       sizes[2].item<int64_t>(), ", ", sizes[3].item<int64_t>(), ", ",
                       sizes[4].item<int64_t>(), ")");
  }
  LoadModule(archive, "actor", *m.actor);
  LoadModule(archive, "q1", *m.q1);
  LoadModule(archive, "q2", *m.q2);
  LoadModule(archive, "q1_target", *m.q1_target);
  LoadModule(archive, "q2_target", *m.q2_target);
  {
    torch::NoGradGuard no_grad;
    m.log_alpha.copy_(log_alpha.to(m.device));
  }
  for (auto [key, opt] :
       {std::pair<const char*, torch::optim::Adam*>{"actor_opt", &m.actor_optimizer},
        {"critic_opt", &m.critic_optimizer},
        {"alpha_opt", &m.alpha_optimizer}}) {
    torch::serialize::InputArchive sub;
    archive.read(key, sub);
    opt->load(sub);
  }
  for (auto* mod : {&m.actor, &m.q1, &m.q2, &m.q1_target, &m.q2_target}) (*mod)->to(m.device);
  m.updates = updates.item<int64_t>();
}

int64_t SacAgent::updates() const { return impl_->updates; }
double SacAgent::alpha() const { return std::exp(impl_->log_alpha.item<double>()); }

}  // namespace tevir::rl
