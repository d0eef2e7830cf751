#include "reward_server/service/server_models.h"

#include <unistd.h>

#include <cstdlib>

#include <spdlog/spdlog.h>

#include "base/check.h"
#include "reward_server/model/bundle.h"
#include "reward_server/model/demo_plan_source.h"
#include "reward_server/service/rnd_bank.h"

namespace tevir {

namespace {

std::unique_ptr<ExplorationSource> MakeExploration(const ServerConfig& config) {
  RndConfig rnd;
  rnd.hidden = config.rnd_hidden;
  rnd.output_dim = config.rnd_output_dim;
  rnd.learning_rate = config.rnd_learning_rate;
  return std::make_unique<RndBank>(config.rnd_dir, rnd);
}

}  // namespace

ServerModels MakeServerModels(const ServerConfig& config) {
  config.Validate();
  if (config.encoder == "pixels") {
    ServerModels m = MakeBasicServerModels(config);
    m.exploration = MakeExploration(config);
    return m;
  }
  const auto bundle = ModelBundle::Load(config.bundle);
  TEVIR_THROW_UNLESS(
      bundle->image_size() == config.image_width && bundle->image_size() == config.image_height,
      "bundle '", config.bundle, "' takes ", bundle->image_size(), "x", bundle->image_size(),
      " images, the config says ", config.image_width, "x", config.image_height);
  TEVIR_THROW_UNLESS(bundle->views() == config.views, "bundle '", config.bundle,
                     "' was trained on other views (or another order) than the config's");
  ServerModels m;
  auto encoder = std::make_unique<BundleImageEncoder>(
      bundle, bundle->EncoderFor(config.fast_encoder, config.continuous_encoder));
  if (config.plan_source == "diffusion") {
    TEVIR_THROW_UNLESS(bundle->horizon() == config.horizon, "bundle '", config.bundle,
                       "' makes plans of H = ", bundle->horizon(), ", the config says ",
                       config.horizon);
    SampleOptions options = bundle->default_sampling();
    if (config.ddim_steps > 0) options.ddim_steps = config.ddim_steps;
    if (config.guidance >= 0) options.guidance = config.guidance;
    const int timesteps = bundle->video().diffusion_config().train_timesteps;
    TEVIR_THROW_UNLESS(options.ddim_steps >= 1 && options.ddim_steps <= timesteps,
                       "plan_source.ddim_steps must be in [1, ", timesteps, "] for bundle '",
                       config.bundle, "', got ", options.ddim_steps);
    m.plans = std::make_unique<DiffusionPlanSource>(bundle, options, config.continuous_encoder);
    spdlog::info("model bundle {} ({}), DDIM {} steps, guidance {}", config.bundle, bundle->id(),
                 options.ddim_steps, options.guidance);
  } else {
    m.plans =
        std::make_unique<DemoPlanSource>(config.demos, config.views, config.horizon, *encoder);
  }
  m.encoder = std::move(encoder);
  m.exploration = MakeExploration(config);
  return m;
}

void UseOneOpenMpThread(char** argv) {
  if (std::getenv("OMP_NUM_THREADS") != nullptr) return;
  ::setenv("OMP_NUM_THREADS", "1", 1);
  ::execv("/proc/self/exe", argv);  // returns only on failure: carry on with the default
}

}  // namespace tevir
