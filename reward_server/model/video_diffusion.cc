#include "reward_server/model/video_diffusion.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "base/check.h"
#include "reward_server/model/torch_util.h"

namespace tevir {
namespace {

namespace nn = torch::nn;

constexpr int64_t kCheckpointMagic = 0x7465766972564431;  // "tevirVD1"

int Groups(int channels) {
  for (int g : {32, 16, 8, 4, 2}) {
    if (channels % g == 0 && channels / g >= 2) return g;
  }
  return 1;
}

// x: B×C×F×H×W. A 2-D convolution applied to every frame.
torch::Tensor SpatialConv(nn::Conv2d& conv, const torch::Tensor& x) {
  const auto b = x.size(0), f = x.size(2);
  auto y = conv->forward(x.transpose(1, 2).reshape({b * f, x.size(1), x.size(3), x.size(4)}));
  return y.reshape({b, f, y.size(1), y.size(2), y.size(3)}).transpose(1, 2);
}

// x: B×C×F×H×W. A 1-D convolution over the frames of every cell.
torch::Tensor TemporalConv(nn::Conv1d& conv, const torch::Tensor& x) {
  const auto b = x.size(0), c = x.size(1), f = x.size(2), h = x.size(3), w = x.size(4);
  auto y = conv->forward(x.permute({0, 3, 4, 1, 2}).reshape({b * h * w, c, f}));
  return y.reshape({b, h, w, y.size(1), f}).permute({0, 3, 4, 1, 2});
}

// Factorised space-time residual block: GN-SiLU-conv3×3 per frame, + embedding, GN-SiLU-conv3×3
// per frame, then a residual temporal conv (kernel 3) across frames.
struct ResBlockImpl : nn::Module {
  ResBlockImpl(int in, int out, int emb)
      : norm1(nn::GroupNormOptions(Groups(in), in)),
        conv1(nn::Conv2dOptions(in, out, 3).padding(1)),
        emb_proj(emb, out),
        norm2(nn::GroupNormOptions(Groups(out), out)),
        conv2(nn::Conv2dOptions(out, out, 3).padding(1)),
        temporal(nn::Conv1dOptions(out, out, 3).padding(1)) {
    register_module("norm1", norm1);
    register_module("conv1", conv1);
    register_module("emb_proj", emb_proj);
    register_module("norm2", norm2);
    register_module("conv2", conv2);
    register_module("temporal", temporal);
    if (in != out) skip = register_module("skip", nn::Conv2d(nn::Conv2dOptions(in, out, 1)));
    // The temporal mixing starts as the identity of its residual.
    torch::NoGradGuard no_grad;
    temporal->weight.zero_();
    temporal->bias.zero_();
  }
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& emb) {
    auto h = SpatialConv(conv1, torch::silu(norm1->forward(x)));
    h = h + emb_proj->forward(torch::silu(emb)).view({emb.size(0), -1, 1, 1, 1});
    h = SpatialConv(conv2, torch::silu(norm2->forward(h)));
    h = h + TemporalConv(temporal, torch::silu(h));
    return (skip.is_empty() ? x : SpatialConv(skip, x)) + h;
  }
  nn::GroupNorm norm1;
  nn::Conv2d conv1;
  nn::Linear emb_proj;
  nn::GroupNorm norm2;
  nn::Conv2d conv2;
  nn::Conv1d temporal;
  nn::Conv2d skip{nullptr};
};
TORCH_MODULE(ResBlock);

// Multi-head self-attention over the cells of each frame, residual, output projection at zero.
struct AttentionImpl : nn::Module {
  AttentionImpl(int channels, int num_heads)
      : heads(num_heads),
        norm(nn::GroupNormOptions(Groups(channels), channels)),
        qkv(nn::Conv1dOptions(channels, 3 * channels, 1)),
        proj(nn::Conv1dOptions(channels, channels, 1)) {
    register_module("norm", norm);
    register_module("qkv", qkv);
    register_module("proj", proj);
    torch::NoGradGuard no_grad;
    proj->weight.zero_();
    proj->bias.zero_();
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const auto b = x.size(0), c = x.size(1), f = x.size(2), h = x.size(3), w = x.size(4);
    auto t = norm->forward(x).transpose(1, 2).reshape({b * f, c, h * w});
    auto q_k_v = qkv->forward(t).reshape({b * f * heads, 3 * c / heads, h * w}).chunk(3, 1);
    const double scale = 1.0 / std::sqrt(static_cast<double>(c / heads));
    auto weights = torch::softmax(q_k_v[0].transpose(1, 2).matmul(q_k_v[1]) * scale, -1);
    auto out = q_k_v[2].matmul(weights.transpose(1, 2)).reshape({b * f, c, h * w});
    out = proj->forward(out).reshape({b, f, c, h, w}).transpose(1, 2);
    return x + out;
  }
  int heads;
  nn::GroupNorm norm;
  nn::Conv1d qkv;
  nn::Conv1d proj;
};
TORCH_MODULE(Attention);

// Sinusoidal embedding of integer timesteps t (B) into `dim` values.
torch::Tensor TimestepEmbedding(const torch::Tensor& t, int dim) {
  const int half = dim / 2;
  auto freqs = torch::exp(torch::arange(half, torch::kFloat32) * (-std::log(10000.0) / half));
  auto args = t.to(torch::kFloat32).unsqueeze(1) * freqs.unsqueeze(0);
  return torch::cat({torch::cos(args), torch::sin(args)}, 1);
}

// The U-Net: input B×(2·V·D)×F×g×g (noisy frames and the first frame repeated over F), output
// B×(V·D)×F×g×g (the v-prediction).
struct VideoUnetImpl : nn::Module {
  explicit VideoUnetImpl(const VideoUnetConfig& c) : config(c) {
    const int ch = c.base_channels, emb = 4 * c.base_channels, fc = c.frame_channels();
    time_mlp = register_module(
        "time_mlp", nn::Sequential(nn::Linear(ch, emb), nn::SiLU(), nn::Linear(emb, emb)));
    text_proj = register_module("text_proj", nn::Linear(c.text_dim, emb));
    in_conv = register_module("in_conv", nn::Conv2d(nn::Conv2dOptions(2 * fc, ch, 3).padding(1)));
    down0a = register_module("down0a", ResBlock(ch, ch, emb));
    down0b = register_module("down0b", ResBlock(ch, ch, emb));
    downsample = register_module("downsample",
                                 nn::Conv2d(nn::Conv2dOptions(ch, ch, 3).stride(2).padding(1)));
    down1a = register_module("down1a", ResBlock(ch, 2 * ch, emb));
    attn1a = register_module("attn1a", Attention(2 * ch, c.heads));
    down1b = register_module("down1b", ResBlock(2 * ch, 2 * ch, emb));
    attn1b = register_module("attn1b", Attention(2 * ch, c.heads));
    mid_a = register_module("mid_a", ResBlock(2 * ch, 2 * ch, emb));
    mid_attn = register_module("mid_attn", Attention(2 * ch, c.heads));
    mid_b = register_module("mid_b", ResBlock(2 * ch, 2 * ch, emb));
    up1a = register_module("up1a", ResBlock(4 * ch, 2 * ch, emb));
    attn_up1 = register_module("attn_up1", Attention(2 * ch, c.heads));
    up1b = register_module("up1b", ResBlock(2 * ch, 2 * ch, emb));
    upsample =
        register_module("upsample", nn::Conv2d(nn::Conv2dOptions(2 * ch, 2 * ch, 3).padding(1)));
    up0a = register_module("up0a", ResBlock(3 * ch, ch, emb));
    up0b = register_module("up0b", ResBlock(ch, ch, emb));
    out_norm = register_module("out_norm", nn::GroupNorm(nn::GroupNormOptions(Groups(ch), ch)));
    out_conv = register_module("out_conv", nn::Conv2d(nn::Conv2dOptions(ch, fc, 3).padding(1)));
  }

  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& t, const torch::Tensor& text) {
    auto emb =
        time_mlp->forward(TimestepEmbedding(t, config.base_channels)) + text_proj->forward(text);
    auto h = SpatialConv(in_conv, x);
    h = down0b->forward(down0a->forward(h, emb), emb);
    auto skip0 = h;
    h = SpatialConv(downsample, h);
    h = attn1a->forward(down1a->forward(h, emb));
    h = attn1b->forward(down1b->forward(h, emb));
    auto skip1 = h;
    h = mid_b->forward(mid_attn->forward(mid_a->forward(h, emb)), emb);
    h = attn_up1->forward(up1a->forward(torch::cat({h, skip1}, 1), emb));
    h = up1b->forward(h, emb);
    h = torch::upsample_nearest3d(h, std::vector<int64_t>{h.size(2), 2 * h.size(3), 2 * h.size(4)});
    h = SpatialConv(upsample, h);
    h = up0a->forward(torch::cat({h, skip0}, 1), emb);
    h = up0b->forward(h, emb);
    return SpatialConv(out_conv, torch::silu(out_norm->forward(h)));
  }

  VideoUnetConfig config;
  nn::Sequential time_mlp{nullptr};
  nn::Linear text_proj{nullptr};
  nn::Conv2d in_conv{nullptr}, downsample{nullptr}, upsample{nullptr}, out_conv{nullptr};
  ResBlock down0a{nullptr}, down0b{nullptr}, down1a{nullptr}, down1b{nullptr};
  ResBlock mid_a{nullptr}, mid_b{nullptr}, up1a{nullptr}, up1b{nullptr}, up0a{nullptr},
      up0b{nullptr};
  Attention attn1a{nullptr}, attn1b{nullptr}, mid_attn{nullptr}, attn_up1{nullptr};
  nn::GroupNorm out_norm{nullptr};
};
TORCH_MODULE(VideoUnet);

// ᾱ_t of the cosine schedule (Nichol & Dhariwal), t = 0..T-1.
torch::Tensor CosineAlphaBar(int steps) {
  auto t = torch::arange(steps + 1, torch::kFloat64) / steps;
  auto f = torch::cos((t + 0.008) / 1.008 * (M_PI / 2)).pow(2);
  auto alpha_bar = f.slice(0, 1) / f[0];
  return alpha_bar.clamp(1e-5, 0.9999).to(torch::kFloat32);
}

// Frames B×F×V×g×g×D (the batch layout) → B×(V·D)×F×g×g.
torch::Tensor ToNet(const torch::Tensor& frames, const VideoUnetConfig& c) {
  const auto b = frames.size(0), f = frames.size(1);
  return frames.reshape({b, f, c.views, c.grid, c.grid, c.latent_channels})
      .permute({0, 2, 5, 1, 3, 4})
      .reshape({b, c.views * c.latent_channels, f, c.grid, c.grid});
}

torch::Tensor FromNet(const torch::Tensor& x, const VideoUnetConfig& c) {
  const auto b = x.size(0), f = x.size(2);
  return x.reshape({b, c.views, c.latent_channels, f, c.grid, c.grid})
      .permute({0, 3, 1, 4, 5, 2})
      .reshape({b, f, c.frame_size()})
      .contiguous();
}

torch::Tensor FromVector(const std::vector<float>& v, std::vector<int64_t> shape) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone();
}

void CheckBatch(const VideoBatch& b, const VideoUnetConfig& c) {
  const size_t n = static_cast<size_t>(b.batch);
  TEVIR_THROW_UNLESS(b.batch >= 1, "a batch needs at least one video");
  TEVIR_THROW_UNLESS(b.first.size() == n * c.frame_size(), "first frames: ", b.first.size(),
                     " floats, expected ", n * c.frame_size());
  TEVIR_THROW_UNLESS(b.target.size() == n * c.frames * c.frame_size(),
                     "target frames: ", b.target.size(), " floats, expected ",
                     n * c.frames * c.frame_size());
  TEVIR_THROW_UNLESS(b.text.size() == n * c.text_dim, "text embeddings: ", b.text.size(),
                     " floats, expected ", n * c.text_dim);
}

}  // namespace

void VideoUnetConfig::Validate() const {
  TEVIR_THROW_UNLESS(views >= 1 && latent_channels >= 1 && frames >= 1 && text_dim >= 1,
                     "views, latent_channels, frames and text_dim must be >= 1");
  TEVIR_THROW_UNLESS(grid >= 2 && grid % 2 == 0, "the latent grid (", grid,
                     ") must be even: the U-Net halves it once");
  TEVIR_THROW_UNLESS(base_channels >= 4 && base_channels % 2 == 0, "base_channels (", base_channels,
                     ") must be even and >= 4");
  TEVIR_THROW_UNLESS(heads >= 1 && (2 * base_channels) % heads == 0, "heads (", heads,
                     ") must divide 2·base_channels");
}

void DiffusionConfig::Validate() const {
  TEVIR_THROW_UNLESS(train_timesteps >= 2, "train_timesteps must be >= 2");
  TEVIR_THROW_UNLESS(cond_dropout >= 0 && cond_dropout < 1, "cond_dropout must be in [0, 1)");
  TEVIR_THROW_UNLESS(learning_rate > 0, "learning_rate must be > 0");
  TEVIR_THROW_UNLESS(ema_decay >= 0 && ema_decay < 1, "ema_decay must be in [0, 1)");
}

struct VideoDiffusion::Impl {
  Impl(const VideoUnetConfig& u, const DiffusionConfig& d)
      : net(u),
        ema(u),
        optimizer(net->parameters(), torch::optim::AdamOptions(d.learning_rate)),
        alpha_bar(CosineAlphaBar(d.train_timesteps)) {
    CopyToEma(0.0);
    ema->eval();
  }

  void CopyToEma(double decay) {
    torch::NoGradGuard no_grad;
    auto src = net->parameters();
    auto dst = ema->parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].mul_(decay).add_(src[i], 1.0 - decay);
  }

  // The v-prediction loss of `batch` under `model`, with draws from `seed`.
  torch::Tensor LossOf(VideoUnet& model, const VideoBatch& batch, const VideoUnetConfig& u,
                       const DiffusionConfig& d, uint64_t seed) const {
    auto gen = at::detail::createCPUGenerator(seed);
    const int64_t b = batch.batch;
    auto first = ToNet(FromVector(batch.first, {b, 1, u.frame_size()}), u);
    // The model generates the change from the first frame (see Sample).
    auto x0 = ToNet(FromVector(batch.target, {b, u.frames, u.frame_size()}), u) - first;
    auto text = FromVector(batch.text, {b, u.text_dim});
    auto t = torch::randint(0, d.train_timesteps, {b}, gen, torch::kInt64);
    auto noise = torch::randn(x0.sizes(), gen, torch::kFloat32);
    auto keep = (torch::rand({b, 1}, gen, torch::kFloat32) >= d.cond_dropout).to(torch::kFloat32);
    text = text * keep;  // the null text is the zero embedding
    auto ab = alpha_bar.index_select(0, t).view({b, 1, 1, 1, 1});
    auto xt = ab.sqrt() * x0 + (1 - ab).sqrt() * noise;
    auto v = ab.sqrt() * noise - (1 - ab).sqrt() * x0;
    auto input = torch::cat({xt, first.expand({b, -1, u.frames, -1, -1})}, 1);
    return torch::mse_loss(model->forward(input, t, text), v);
  }

  VideoUnet net;
  VideoUnet ema;
  torch::optim::Adam optimizer;
  torch::Tensor alpha_bar;
};

VideoDiffusion::VideoDiffusion(const VideoUnetConfig& unet, const DiffusionConfig& diffusion,
                               uint64_t seed)
    : unet_(unet), diffusion_(diffusion) {
  unet_.Validate();
  diffusion_.Validate();
  torch::manual_seed(seed);
  impl_ = std::make_unique<Impl>(unet_, diffusion_);
}

VideoDiffusion::~VideoDiffusion() = default;
VideoDiffusion::VideoDiffusion(VideoDiffusion&&) noexcept = default;
VideoDiffusion& VideoDiffusion::operator=(VideoDiffusion&&) noexcept = default;

int64_t VideoDiffusion::parameter_count() const { return torch_util::ParameterCount(*impl_->net); }

double VideoDiffusion::TrainStep(const VideoBatch& batch, uint64_t seed) {
  return TrainStep(batch, seed, diffusion_.ema_decay);
}

double VideoDiffusion::TrainStep(const VideoBatch& batch, uint64_t seed, double ema_decay) {
  TEVIR_THROW_UNLESS(ema_decay >= 0 && ema_decay < 1, "ema_decay must be in [0, 1), got ",
                     ema_decay);
  CheckBatch(batch, unet_);
  impl_->net->train();
  auto loss = impl_->LossOf(impl_->net, batch, unet_, diffusion_, seed);
  impl_->optimizer.zero_grad();
  loss.backward();
  torch::nn::utils::clip_grad_norm_(impl_->net->parameters(), 1.0);
  impl_->optimizer.step();
  impl_->CopyToEma(ema_decay);
  return loss.item<double>();
}

double VideoDiffusion::Loss(const VideoBatch& batch, uint64_t seed) const {
  CheckBatch(batch, unet_);
  torch::NoGradGuard no_grad;
  return impl_->LossOf(impl_->ema, batch, unet_, diffusion_, seed).item<double>();
}

std::vector<float> VideoDiffusion::Sample(const std::vector<float>& first,
                                          const std::vector<float>& text,
                                          const SampleOptions& options) const {
  return std::move(SampleBatch({&first}, {&text}, {options.seed}, options).front());
}

std::vector<std::vector<float>> VideoDiffusion::SampleBatch(
    const std::vector<const std::vector<float>*>& firsts,
    const std::vector<const std::vector<float>*>& texts, const std::vector<uint64_t>& seeds,
    const SampleOptions& options) const {
  const VideoUnetConfig& u = unet_;
  TEVIR_THROW_UNLESS(!firsts.empty(), "a batch needs at least one video");
  TEVIR_THROW_UNLESS(texts.size() == firsts.size() && seeds.size() == firsts.size(), "a batch of ",
                     firsts.size(), " first frames has ", texts.size(), " text embeddings and ",
                     seeds.size(), " seeds");
  for (size_t i = 0; i < firsts.size(); ++i) {
    TEVIR_THROW_UNLESS(firsts[i] != nullptr && texts[i] != nullptr, "video ", i,
                       ": no first frame or text");
    TEVIR_THROW_UNLESS(firsts[i]->size() == static_cast<size_t>(u.frame_size()),
                       "first frame: ", firsts[i]->size(), " floats, expected ", u.frame_size());
    TEVIR_THROW_UNLESS(texts[i]->size() == static_cast<size_t>(u.text_dim),
                       "text embedding: ", texts[i]->size(), " floats, expected ", u.text_dim);
  }
  TEVIR_THROW_UNLESS(options.ddim_steps >= 1 && options.ddim_steps <= diffusion_.train_timesteps,
                     "ddim_steps must be in [1, ", diffusion_.train_timesteps, "], got ",
                     options.ddim_steps);
  TEVIR_THROW_UNLESS(std::isfinite(options.guidance) && options.guidance >= 0,
                     "guidance must be finite and >= 0");
  torch::NoGradGuard no_grad;
  const int64_t b = static_cast<int64_t>(firsts.size());
  std::vector<torch::Tensor> conds, text_rows, noises;
  for (int64_t i = 0; i < b; ++i) {
    conds.push_back(ToNet(FromVector(*firsts[i], {1, 1, u.frame_size()}), u));
    text_rows.push_back(FromVector(*texts[i], {1, u.text_dim}));
    // Each video's noise comes from its own generator, so a video does not depend on the
    // others in its batch: the same seed gives the same video alone or batched.
    auto gen = at::detail::createCPUGenerator(seeds[i]);
    noises.push_back(
        torch::randn({1, u.frame_channels(), u.frames, u.grid, u.grid}, gen, torch::kFloat32));
  }
  const auto first = torch::cat(conds, 0);  // B×(V·D)×1×g×g
  auto cond = first.expand({b, -1, u.frames, -1, -1});
  auto text_t = torch::cat(text_rows, 0);
  auto x = torch::cat(noises, 0);
  const bool guided = options.guidance != 1.0;
  if (guided) {
    // Rows 0..B−1 are conditioned on the text, rows B..2B−1 on the null text.
    cond = torch::cat({cond, cond}, 0);
    text_t = torch::cat({text_t, torch::zeros_like(text_t)}, 0);
  }
  const auto& alpha_bar = impl_->alpha_bar;
  const int n = options.ddim_steps, big_t = diffusion_.train_timesteps;
  for (int i = 0; i < n; ++i) {
    // n evenly spaced timesteps from T−1 down (the last is about T/n); the final update goes
    // to ᾱ = 1, the clean sample.
    const int64_t t =
        (big_t - 1) -
        static_cast<int64_t>(std::llround(static_cast<double>(i) * (big_t - 1) / std::max(1, n)));
    const int64_t t_prev =
        i + 1 < n
            ? (big_t - 1) -
                  static_cast<int64_t>(std::llround(static_cast<double>(i + 1) * (big_t - 1) / n))
            : -1;
    auto x_in = guided ? torch::cat({x, x}, 0) : x;
    auto v = impl_->ema->forward(torch::cat({x_in, cond}, 1),
                                 torch::full({x_in.size(0)}, t, torch::kInt64), text_t);
    if (guided) {
      auto parts = v.chunk(2, 0);
      v = parts[1] + options.guidance * (parts[0] - parts[1]);
    }
    const double ab = alpha_bar[t].item<double>();
    auto x0 = std::sqrt(ab) * x - std::sqrt(1 - ab) * v;
    auto eps = std::sqrt(1 - ab) * x + std::sqrt(ab) * v;
    const double ab_prev = t_prev >= 0 ? alpha_bar[t_prev].item<double>() : 1.0;
    x = std::sqrt(ab_prev) * x0 + std::sqrt(1 - ab_prev) * eps;
  }
  // x is the change from the first frame: the static scene costs the model nothing.
  auto out = FromNet(x + first.expand({b, -1, u.frames, -1, -1}), u);
  std::vector<std::vector<float>> videos;
  const int64_t per = out.numel() / b;
  for (int64_t i = 0; i < b; ++i) {
    const float* p = out.data_ptr<float>() + i * per;
    videos.emplace_back(p, p + per);
  }
  return videos;
}

void VideoDiffusion::Save(const std::string& path, bool training) const {
  torch::serialize::OutputArchive archive, net, ema;
  impl_->ema->save(ema);
  if (training) {
    impl_->net->save(net);
    archive.write("net", net);
  }
  archive.write("ema", ema);
  archive.write("tevir_magic", torch::tensor({kCheckpointMagic}, torch::kInt64));
  archive.write("unet", torch::tensor({int64_t{unet_.views}, int64_t{unet_.latent_channels},
                                       int64_t{unet_.grid}, int64_t{unet_.frames},
                                       int64_t{unet_.base_channels}, int64_t{unet_.text_dim},
                                       int64_t{unet_.heads}, int64_t{diffusion_.train_timesteps}},
                                      torch::kInt64));
  archive.write("diffusion", torch::tensor({diffusion_.cond_dropout, diffusion_.learning_rate,
                                            diffusion_.ema_decay},
                                           torch::kFloat64));
  try {
    archive.save_to(path);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "cannot write video model '", path,
                       "': ", e.what_without_backtrace());
  }
}

VideoDiffusion VideoDiffusion::Load(const std::string& path) {
  TEVIR_THROW_UNLESS(std::filesystem::exists(path), "video model '", path, "' does not exist");
  torch::serialize::InputArchive archive, net, ema;
  torch::Tensor magic, sizes, settings;
  try {
    archive.load_from(path);
    archive.read("tevir_magic", magic);
    archive.read("unet", sizes);
    archive.read("diffusion", settings);
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "' is not a tevir video model: ", e.what_without_backtrace());
  }
  TEVIR_THROW_UNLESS(magic.numel() == 1 && magic.item<int64_t>() == kCheckpointMagic, "'", path,
                     "' is not a tevir video model (wrong magic)");
  TEVIR_THROW_UNLESS(sizes.numel() == 8 && settings.numel() == 3, "'", path,
                     "' has a malformed size record");
  VideoUnetConfig u;
  u.views = static_cast<int>(sizes[0].item<int64_t>());
  u.latent_channels = static_cast<int>(sizes[1].item<int64_t>());
  u.grid = static_cast<int>(sizes[2].item<int64_t>());
  u.frames = static_cast<int>(sizes[3].item<int64_t>());
  u.base_channels = static_cast<int>(sizes[4].item<int64_t>());
  u.text_dim = static_cast<int>(sizes[5].item<int64_t>());
  u.heads = static_cast<int>(sizes[6].item<int64_t>());
  DiffusionConfig d;
  d.train_timesteps = static_cast<int>(sizes[7].item<int64_t>());
  d.cond_dropout = settings[0].item<double>();
  d.learning_rate = settings[1].item<double>();
  d.ema_decay = settings[2].item<double>();
  VideoDiffusion model(u, d, 0);
  try {
    archive.read("ema", ema);
    model.impl_->ema->load(ema);
    if (archive.try_read("net", net)) {
      model.impl_->net->load(net);
    } else {
      // Inference-only file: the trained weights start as the averaged ones.
      torch::NoGradGuard no_grad;
      auto src = model.impl_->ema->parameters();
      auto dst = model.impl_->net->parameters();
      for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
    }
  } catch (const c10::Error& e) {
    TEVIR_THROW_UNLESS(false, "'", path,
                       "': weights do not fit the recorded sizes: ", e.what_without_backtrace());
  }
  return model;
}

void VideoDiffusion::SaveOptimizer(const std::string& path) const {
  torch_util::SaveOptimizer(impl_->optimizer, path);
}

void VideoDiffusion::LoadOptimizer(const std::string& path) {
  torch_util::LoadOptimizer(impl_->optimizer, path);
}

}  // namespace tevir
