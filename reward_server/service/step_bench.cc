// `tevir-server bench-step`: where a rewarded step's CPU time goes (server_bench.h).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "base/check.h"
#include "reward_server/core/episode_reward.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/compute_rate.h"
#include "reward_server/model/vq_autoencoder.h"
#include "reward_server/service/observation_decoder.h"
#include "reward_server/service/server_bench.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"

namespace tevir {
namespace {

using Clock = std::chrono::steady_clock;

double Us(Clock::time_point since) {
  return std::chrono::duration<double, std::micro>(Clock::now() - since).count();
}

// A drawn first frame: smooth shading, a few boxes and noise, so PNG has something to code.
RgbImage DrawnView(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pos(0, std::max(width, height) - 1), noise(0, 12);
  RgbImage im(width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      uint8_t* p = &im.pixels[static_cast<size_t>((y * width + x) * 3)];
      p[0] = static_cast<uint8_t>(60 + 2 * x + noise(rng));
      p[1] = static_cast<uint8_t>(80 + y + noise(rng));
      p[2] = static_cast<uint8_t>(120 + noise(rng));
    }
  }
  for (int b = 0; b < 3; ++b) {
    const int x0 = pos(rng) % width, y0 = pos(rng) % height;
    for (int y = y0; y < std::min(height, y0 + height / 6); ++y) {
      for (int x = x0; x < std::min(width, x0 + width / 5); ++x) {
        uint8_t* p = &im.pixels[static_cast<size_t>((y * width + x) * 3)];
        p[0] = static_cast<uint8_t>(200 - 40 * b);
        p[1] = static_cast<uint8_t>(40 + 60 * b);
        p[2] = 30;
      }
    }
  }
  return im;
}

}  // namespace

nlohmann::json RunStepBench(const StepBenchOptions& options) {
  TEVIR_THROW_UNLESS(options.encoding == "raw" || options.encoding == "png",
                     "encoding must be raw or png, got '", options.encoding, "'");
  TEVIR_THROW_UNLESS(options.batch >= 1 && options.batch <= 256, "batch must be in [1, 256]");
  TEVIR_THROW_UNLESS(options.runs >= 10, "runs must be >= 10");
  const ServerConfig config = LoadServerConfig(options.config_path);
  ServerModels models = MakeServerModels(config);
  const int w = config.image_width, h = config.image_height;

  // The observations: the frames of a plan made from a drawn first frame.
  std::vector<RgbImage> first;
  for (size_t v = 0; v < config.views.size(); ++v) {
    first.push_back(DrawnView(w, h, static_cast<uint32_t>(v + 1)));
  }
  std::vector<const RgbImage*> first_ptrs;
  for (const RgbImage& im : first) first_ptrs.push_back(&im);
  const MultiViewLatent z0 = models.encoder->EncodeViews(first_ptrs);
  const std::string task = config.tasks.empty() ? "drawer-open" : config.tasks.begin()->first;
  const PlanFrames plan =
      models.plans->MakePlan(PlanRequest{task, "Open a drawer.", 1, &first, &z0});
  std::vector<msg::Observation> observations;
  for (size_t f = 0; f < plan.images.size(); ++f) {
    msg::Observation o;
    o.source = "bench";
    o.episode = 1;
    o.step = static_cast<uint32_t>(f);
    for (size_t v = 0; v < config.views.size(); ++v) {
      const RgbImage& im = plan.images[f][v];
      if (options.encoding == "raw") {
        o.views.push_back(msg::Image{config.views[v], static_cast<uint32_t>(im.width),
                                     static_cast<uint32_t>(im.height), msg::Encoding::kRgb8,
                                     im.pixels});
      } else {
        o.views.push_back(msg::Image{config.views[v], static_cast<uint32_t>(im.width),
                                     static_cast<uint32_t>(im.height), msg::Encoding::kPng,
                                     EncodePng(im)});
      }
    }
    observations.push_back(std::move(o));
  }
  const ObservationLimits limits{w, h, config.max_image_bytes};
  const size_t n = observations.size();

  // Decoding.
  std::vector<std::vector<RgbImage>> decoded(n);
  for (size_t i = 0; i < n; ++i)
    decoded[i] = DecodeObservation(observations[i], config.views, limits);
  auto t0 = Clock::now();
  for (int r = 0; r < options.runs; ++r) {
    auto images = DecodeObservation(observations[static_cast<size_t>(r) % n], config.views, limits);
    TEVIR_THROW_UNLESS(images.size() == config.views.size(), "decoding lost a view");
  }
  const double decode_us = Us(t0) / options.runs;

  // Encoding, one observation at a time and in micro-batches.
  std::vector<std::vector<const RgbImage*>> ptrs(n);
  for (size_t i = 0; i < n; ++i) {
    for (const RgbImage& im : decoded[i]) ptrs[i].push_back(&im);
  }
  std::vector<MultiViewLatent> latents(n);
  for (size_t i = 0; i < n; ++i) latents[i] = models.encoder->EncodeViews(ptrs[i]);
  t0 = Clock::now();
  for (int r = 0; r < options.runs; ++r) {
    models.encoder->EncodeViews(ptrs[static_cast<size_t>(r) % n]);
  }
  const double encode_us = Us(t0) / options.runs;
  std::vector<std::vector<const RgbImage*>> batch;
  for (int i = 0; i < options.batch; ++i) batch.push_back(ptrs[static_cast<size_t>(i) % n]);
  const int batches = std::max(3, options.runs / options.batch);
  models.encoder->EncodeBatch(batch);  // warm-up
  t0 = Clock::now();
  for (int r = 0; r < batches; ++r) models.encoder->EncodeBatch(batch);
  const double encode_batched_us = Us(t0) / (batches * options.batch);

  // The reward core (with RND when the config has it), over 150-step episodes.
  const RewardParams params = config.ParamsFor(task);
  const ViewSet views{config.views, config.WeightsFor(task)};
  ExplorationTerm* exploration =
      params.beta > 0 && models.exploration != nullptr
          ? models.exploration->ForTask(
                task, static_cast<int>(config.views.size()) * models.encoder->latent_dim())
          : nullptr;
  double reward_us = 0;
  {
    std::unique_ptr<EpisodeReward> episode;
    t0 = Clock::now();
    for (int r = 0; r < options.runs; ++r) {
      if (r % 150 == 0) {
        const double paused = Us(t0);
        episode = std::make_unique<EpisodeReward>(plan.latents, views, params, exploration);
        t0 = Clock::now() - std::chrono::microseconds(static_cast<int64_t>(paused));
      }
      episode->Step(latents[static_cast<size_t>(r) % n]);
    }
    reward_us = Us(t0) / options.runs;
  }

  // The compute limit.
  nlohmann::json out = {{"config", options.config_path},
                        {"encoding", options.encoding},
                        {"views", config.views.size()},
                        {"batch", options.batch},
                        {"runs", options.runs},
                        {"decode_us", decode_us},
                        {"encode_us", encode_us},
                        {"encode_batched_us", encode_batched_us},
                        {"reward_us", reward_us},
                        {"step_us", decode_us + encode_us + reward_us},
                        {"step_batched_us", decode_us + encode_batched_us + reward_us},
                        {"torch_threads", TorchThreads()}};
  const double square = MatrixProductGflops(1024, 1024, 1024);
  out["gemm_gflops"] = {{"square_1024", square}};
  if (config.encoder == "vq") {
    // The loaded bundle's own sizes, rather than the manifest read again by hand.
    const auto bundle = ModelBundle::Load(config.bundle);
    const VqConfig vq = bundle->autoencoder().config();
    bundle->EncoderFor(config.fast_encoder);  // throws when the bundle has none
    const double per_image =
        config.fast_encoder ? bundle->fast_encoder()->config().Flops() : vq.EncoderFlops();
    const double per_step = per_image * static_cast<double>(config.views.size());
    // The largest layer as im2col makes it: (C_out × C_in·k²) by (C_in·k² × outputs).
    const int64_t side = vq.image_size / 2;
    out["gemm_gflops"]["conv_shaped"] =
        MatrixProductGflops(vq.channels, int64_t{vq.channels} * 16, side * side * options.batch);
    out["encoder_mflop"] = per_step * 1e-6;
    out["encoder_gflops"] = per_step / (encode_batched_us * 1e3);
    out["encoder_gflops_alone"] = per_step / (encode_us * 1e3);
    out["decoder_mflop_per_image"] = vq.DecoderFlops() * 1e-6;
  }
  return out;
}

}  // namespace tevir
