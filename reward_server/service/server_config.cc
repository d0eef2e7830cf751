#include "reward_server/service/server_config.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include <yaml-cpp/yaml.h>

#include "base/check.h"
#include "base/yaml_read.h"
#include "idl/dds_config_yaml.h"
#include "reward_server/core/multi_view.h"

namespace tevir {
namespace {

TaskDefaults Paper(double theta, double left, double top, double close) {
  TaskDefaults d;
  d.params.theta = theta;
  d.weights = {{"left", left}, {"top", top}, {"close", close}};
  return d;
}

// Projections already read, by normalised path: tasks naming the same file share one copy.
using ProjectionCache = std::map<std::string, std::shared_ptr<const LatentProjection>>;

// `dir`: the config file's folder, against which a relative `projection` path is read.
void ReadTaskDefaults(const YAML::Node& node, TaskDefaults* out, const std::string& where,
                      const std::filesystem::path& dir, ProjectionCache* projections) {
  CheckYamlKeys(node,
                {"theta", "theta_frames", "alpha", "beta", "use_sparse", "centred", "projection",
                 "unlock_ahead", "progress_between", "between_from", "progress_from", "dist_to",
                 "success_theta", "weights"},
                where);
  ReadYaml(node, "theta", &out->params.theta, where);
  ReadYaml(node, "theta_frames", &out->params.theta_frames, where);
  ReadYaml(node, "alpha", &out->params.alpha, where);
  ReadYaml(node, "beta", &out->params.beta, where);
  ReadYaml(node, "use_sparse", &out->params.use_sparse, where);
  ReadYaml(node, "centred", &out->params.centred, where);
  ReadYaml(node, "unlock_ahead", &out->params.unlock_ahead, where);
  ReadYaml(node, "progress_between", &out->params.progress_between, where);
  // The named choices, each optional: `key`'s string is parsed by `parse`, naming the key.
  const auto read_choice = [&](const char* key, auto parse, auto* value) {
    if (!node[key]) return;
    std::string text;
    ReadYaml(node, key, &text, where);
    *value = parse(text, where + "." + key);
  };
  read_choice("between_from", ParseBetweenFrom, &out->params.between_from);
  read_choice("progress_from", ParseProgressFrom, &out->params.progress_from);
  read_choice("dist_to", ParseDistTo, &out->params.dist_to);
  if (node["success_theta"]) {
    double theta = 0.0;
    ReadYaml(node, "success_theta", &theta, where);
    out->params.success_theta = theta;
  }
  if (node["projection"]) {
    std::string file;
    ReadYaml(node, "projection", &file, where);
    std::filesystem::path path = file;
    if (path.is_relative()) path = dir / path;
    const std::string key = path.lexically_normal().string();
    try {
      std::shared_ptr<const LatentProjection>& cached = (*projections)[key];
      if (cached == nullptr) cached = LoadProjection(key);
      out->params.projection = cached;
    } catch (const InvalidArgument& e) {
      TEVIR_THROW_UNLESS(false, where, ".projection: ", e.what());
    }
  }
  if (node["weights"]) {
    TEVIR_THROW_UNLESS(node["weights"].IsMap(), where, ".weights must map view names to numbers");
    for (const auto& kv : node["weights"]) {
      out->weights[kv.first.as<std::string>()] = kv.second.as<double>();
    }
  }
}

}  // namespace

std::map<std::string, TaskDefaults> PaperTaskDefaults() {
  return {
      {"button-press-topdown", Paper(0.8, 0.5, 0.8, 0.4)},
      {"button-press", Paper(0.8, 0.5, 0.8, 0.4)},
      {"coffee-button", Paper(0.8, 0.4, 0.8, 0.5)},
      {"door-close", Paper(0.9, 0.2, 0.8, 0.3)},
      {"door-open", Paper(0.7, 0.3, 0.8, 0.5)},
      {"drawer-close", Paper(0.8, 0.8, 0.4, 0.4)},
      {"drawer-open", Paper(0.8, 0.5, 0.2, 0.7)},
      {"handle-press-side", Paper(0.8, 0.3, 0.8, 0.5)},
      {"handle-press", Paper(0.8, 0.3, 0.8, 0.5)},
      {"window-close", Paper(0.8, 0.2, 0.8, 0.2)},
      {"window-open", Paper(0.7, 0.3, 0.8, 0.5)},
  };
}

RewardParams ServerConfig::ParamsFor(const std::string& task_name) const {
  auto it = tasks.find(task_name);
  return it == tasks.end() ? defaults.params : it->second.params;
}

std::vector<double> ServerConfig::WeightsFor(const std::string& task_name) const {
  auto it = tasks.find(task_name);
  std::vector<double> out;
  for (const std::string& view : views) {
    double w = 1.0;
    if (auto d = defaults.weights.find(view); d != defaults.weights.end()) w = d->second;
    if (it != tasks.end()) {
      if (auto t = it->second.weights.find(view); t != it->second.weights.end()) w = t->second;
    }
    out.push_back(w);
  }
  return out;
}

void ServerConfig::Validate() const {
  TEVIR_THROW_UNLESS(!server_id.empty(), "server_id must not be empty");
  TEVIR_THROW_UNLESS(image_width > 0 && image_height > 0, "image size must be positive, got ",
                     image_width, "x", image_height);
  TEVIR_THROW_UNLESS(encoder == "pixels" || encoder == "vq", "unknown encoder '", encoder,
                     "' (known: pixels, vq)");
  TEVIR_THROW_UNLESS(plan_source == "demo" || plan_source == "diffusion", "unknown plan_source '",
                     plan_source, "' (known: demo, diffusion)");
  TEVIR_THROW_UNLESS(plan_source != "diffusion" || encoder == "vq",
                     "plan_source 'diffusion' needs encoder 'vq' (the plan lives in its latent "
                     "space)");
  TEVIR_THROW_UNLESS(encoder != "vq" || !bundle.empty(),
                     "encoder 'vq' needs a model bundle ('bundle:')");
  TEVIR_THROW_UNLESS(!fast_encoder || encoder == "vq",
                     "encoder.fast needs encoder kind 'vq' (the bundle's fast encoder)");
  TEVIR_THROW_UNLESS(!continuous_encoder || encoder == "vq",
                     "encoder.continuous needs encoder kind 'vq' (the bundle's autoencoder)");
  TEVIR_THROW_UNLESS(!(continuous_encoder && fast_encoder),
                     "encoder.continuous and encoder.fast exclude each other (the fast encoder "
                     "is distilled to the quantised codes)");
  TEVIR_THROW_UNLESS(std::isfinite(guidance), "guidance must be finite");
  TEVIR_THROW_UNLESS(horizon >= 1, "horizon must be >= 1, got ", horizon);
  TEVIR_THROW_UNLESS(plan_source != "demo" || !demos.empty(),
                     "plan_source 'demo' needs at least one entry under 'demos'");
  TEVIR_THROW_UNLESS(workers >= 1 && workers <= 256, "workers must be in [1, 256], got ", workers);
  TEVIR_THROW_UNLESS(shard_count >= 1 && shard_index >= 0 && shard_index < shard_count,
                     "shard.index must be in [0, shard.count), got ", shard_index, " of ",
                     shard_count);
  TEVIR_THROW_UNLESS(plan_workers >= 1 && plan_workers <= 64,
                     "plan_workers must be in [1, 64], got ", plan_workers);
  TEVIR_THROW_UNLESS(plan_nice >= 0 && plan_nice <= 19, "plan_nice must be in [0, 19], got ",
                     plan_nice);
  TEVIR_THROW_UNLESS(plan_batch >= 1 && plan_batch <= 64, "plan_batch must be in [1, 64], got ",
                     plan_batch);
  TEVIR_THROW_UNLESS(encode_batch >= 1 && encode_batch <= 256,
                     "encode_batch must be in [1, 256], got ", encode_batch);
  TEVIR_THROW_UNLESS(encode_wait_us >= 0 && encode_wait_us <= 100000,
                     "encode_wait_us must be in [0, 100000], got ", encode_wait_us);
  TEVIR_THROW_UNLESS(max_episodes >= 1, "max_episodes must be >= 1");
  TEVIR_THROW_UNLESS(max_queue_per_worker >= 1, "max_queue_per_worker must be >= 1");
  TEVIR_THROW_UNLESS(max_pending_per_episode >= 1, "max_pending_per_episode must be >= 1");
  TEVIR_THROW_UNLESS(std::isfinite(task_wait_s) && task_wait_s > 0, "task_wait_s must be > 0");
  TEVIR_THROW_UNLESS(std::isfinite(restart_task_wait_s) && restart_task_wait_s > 0,
                     "restart_task_wait_s must be > 0");
  TEVIR_THROW_UNLESS(std::isfinite(idle_timeout_s) && idle_timeout_s > 0,
                     "idle_timeout_s must be > 0");
  TEVIR_THROW_UNLESS(std::isfinite(heartbeat_s) && heartbeat_s > 0, "heartbeat_s must be > 0");
  TEVIR_THROW_UNLESS(max_image_bytes > 0, "max_image_bytes must be > 0");
  TEVIR_THROW_UNLESS(ended_memory >= 1, "ended_memory must be >= 1, got ", ended_memory);
  TEVIR_THROW_UNLESS(max_name_bytes >= 16, "max_name_bytes must be >= 16");
  TEVIR_THROW_UNLESS(max_text_bytes >= 16, "max_text_bytes must be >= 16");
  // Every task's parameters and weights must make a valid reward.
  ViewSet set{views, WeightsFor("")};
  set.Validate();
  TEVIR_THROW_UNLESS(std::isfinite(rnd_save_every_s) && rnd_save_every_s > 0,
                     "rnd.save_every_s must be > 0");
  TEVIR_THROW_UNLESS(rnd_hidden >= 1 && rnd_output_dim >= 1, "rnd sizes must be >= 1");
  TEVIR_THROW_UNLESS(std::isfinite(rnd_learning_rate) && rnd_learning_rate > 0,
                     "rnd.learning_rate must be > 0");
  // θ_h, when given, needs one value per plan frame.
  const auto check_frames = [this](const RewardParams& params, const char* key) {
    TEVIR_THROW_UNLESS(
        params.theta_frames.empty() || static_cast<int>(params.theta_frames.size()) == horizon, key,
        " has ", params.theta_frames.size(), " values, horizon is ", horizon);
  };
  // A projection must map exactly the server's views (its latent size is checked per plan).
  const auto check_projection = [this](const RewardParams& params) {
    if (params.projection) params.projection->CheckFits(views, {});
  };
  defaults.params.Validate();
  check_frames(defaults.params, "defaults.theta_frames");
  check_projection(defaults.params);
  for (const auto& [name, task] : tasks) {
    try {
      task.params.Validate();
      check_frames(task.params, "theta_frames");
      check_projection(task.params);
      ViewSet{views, WeightsFor(name)}.Validate();
    } catch (const InvalidArgument& e) {
      TEVIR_THROW_UNLESS(false, "task '", name, "': ", e.what());
    }
  }
}

ServerConfig LoadServerConfig(const std::string& path) {
  namespace fs = std::filesystem;
  TEVIR_THROW_UNLESS(fs::exists(path), "config file '", path, "' does not exist");
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "cannot parse config '", path, "': ", e.what());
  }
  ServerConfig c;
  if (root.IsNull()) {
    c.Validate();
    return c;
  }
  const std::string where = "'" + path + "'";
  try {
    CheckYamlKeys(
        root,
        {"server_id",      "dds",      "views",        "image",     "encoder",    "plan_source",
         "bundle",         "workers",  "plan_workers", "plan_nice", "plan_batch", "encode_batch",
         "encode_wait_us", "rnd",      "state",        "shard",     "limits",     "heartbeat_s",
         "log_level",      "defaults", "tasks"},
        where);
    ReadYaml(root, "server_id", &c.server_id, where);
    ReadYaml(root, "heartbeat_s", &c.heartbeat_s, where);
    ReadYaml(root, "log_level", &c.log_level, where);
    ReadYaml(root, "workers", &c.workers, where);
    ReadYaml(root, "plan_workers", &c.plan_workers, where);
    ReadYaml(root, "plan_nice", &c.plan_nice, where);
    ReadYaml(root, "plan_batch", &c.plan_batch, where);
    ReadYaml(root, "encode_batch", &c.encode_batch, where);
    ReadYaml(root, "encode_wait_us", &c.encode_wait_us, where);
    ReadYaml(root, "views", &c.views, where);
    dds::ReadDdsConfig(root["dds"], "dds", fs::absolute(path).parent_path(), &c.dds);
    if (const YAML::Node image = root["image"]) {
      CheckYamlKeys(image, {"width", "height"}, "image");
      ReadYaml(image, "width", &c.image_width, "image");
      ReadYaml(image, "height", &c.image_height, "image");
    }
    if (const YAML::Node enc = root["encoder"]) {
      CheckYamlKeys(enc, {"kind", "side", "fast", "continuous"}, "encoder");
      ReadYaml(enc, "kind", &c.encoder, "encoder");
      ReadYaml(enc, "side", &c.pixel_side, "encoder");
      ReadYaml(enc, "fast", &c.fast_encoder, "encoder");
      ReadYaml(enc, "continuous", &c.continuous_encoder, "encoder");
    }
    if (const YAML::Node plan = root["plan_source"]) {
      CheckYamlKeys(plan, {"kind", "horizon", "demos", "ddim_steps", "guidance"}, "plan_source");
      ReadYaml(plan, "kind", &c.plan_source, "plan_source");
      ReadYaml(plan, "horizon", &c.horizon, "plan_source");
      ReadYaml(plan, "ddim_steps", &c.ddim_steps, "plan_source");
      ReadYaml(plan, "guidance", &c.guidance, "plan_source");
      if (const YAML::Node demos = plan["demos"]) {
        const fs::path base = fs::absolute(path).parent_path();
        for (const auto& kv : demos) {
          std::string task = kv.first.as<std::string>();
          if (task == "default") task = "";
          fs::path dir = kv.second.as<std::string>();
          if (dir.is_relative()) dir = base / dir;
          c.demos[task] = dir.lexically_normal().string();
        }
      }
    }
    if (const YAML::Node shard = root["shard"]) {
      CheckYamlKeys(shard, {"index", "count"}, "shard");
      ReadYaml(shard, "index", &c.shard_index, "shard");
      ReadYaml(shard, "count", &c.shard_count, "shard");
    }
    if (const YAML::Node rnd = root["rnd"]) {
      CheckYamlKeys(rnd, {"dir", "save_every_s", "hidden", "output_dim", "learning_rate"}, "rnd");
      if (rnd["dir"]) {
        fs::path dir = rnd["dir"].as<std::string>();
        if (dir.is_relative()) dir = fs::absolute(path).parent_path() / dir;
        c.rnd_dir = dir.lexically_normal().string();
      }
      ReadYaml(rnd, "save_every_s", &c.rnd_save_every_s, "rnd");
      ReadYaml(rnd, "hidden", &c.rnd_hidden, "rnd");
      ReadYaml(rnd, "output_dim", &c.rnd_output_dim, "rnd");
      ReadYaml(rnd, "learning_rate", &c.rnd_learning_rate, "rnd");
    }
    if (const YAML::Node state = root["state"]) {
      CheckYamlKeys(state, {"dir"}, "state");
      if (state["dir"]) {
        fs::path dir = state["dir"].as<std::string>();
        if (dir.is_relative()) dir = fs::absolute(path).parent_path() / dir;
        c.state_dir = dir.lexically_normal().string();
      }
    }
    if (const YAML::Node bundle = root["bundle"]) {
      fs::path dir = bundle.as<std::string>();
      if (dir.is_relative()) dir = fs::absolute(path).parent_path() / dir;
      c.bundle = dir.lexically_normal().string();
    }
    if (const YAML::Node limits = root["limits"]) {
      CheckYamlKeys(limits,
                    {"max_episodes", "max_queue_per_worker", "max_pending_per_episode",
                     "task_wait_s", "restart_task_wait_s", "idle_timeout_s", "max_image_bytes",
                     "ended_memory", "max_name_bytes", "max_text_bytes"},
                    "limits");
      ReadYaml(limits, "max_episodes", &c.max_episodes, "limits");
      ReadYaml(limits, "max_queue_per_worker", &c.max_queue_per_worker, "limits");
      ReadYaml(limits, "max_pending_per_episode", &c.max_pending_per_episode, "limits");
      ReadYaml(limits, "task_wait_s", &c.task_wait_s, "limits");
      ReadYaml(limits, "restart_task_wait_s", &c.restart_task_wait_s, "limits");
      ReadYaml(limits, "idle_timeout_s", &c.idle_timeout_s, "limits");
      ReadYaml(limits, "max_image_bytes", &c.max_image_bytes, "limits");
      ReadYaml(limits, "ended_memory", &c.ended_memory, "limits");
      ReadYaml(limits, "max_name_bytes", &c.max_name_bytes, "limits");
      ReadYaml(limits, "max_text_bytes", &c.max_text_bytes, "limits");
    }
    const fs::path config_dir = fs::absolute(path).parent_path();
    ProjectionCache projections;
    if (const YAML::Node d = root["defaults"])
      ReadTaskDefaults(d, &c.defaults, "defaults", config_dir, &projections);
    if (const YAML::Node tasks = root["tasks"]) {
      TEVIR_THROW_UNLESS(tasks.IsMap(), "tasks must map task names to parameters");
      for (const auto& kv : tasks) {
        const std::string name = kv.first.as<std::string>();
        TaskDefaults t = c.tasks.count(name) ? c.tasks[name] : TaskDefaults{c.defaults.params, {}};
        ReadTaskDefaults(kv.second, &t, "tasks." + name, config_dir, &projections);
        c.tasks[name] = t;
      }
    }
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "config ", where, ": ", e.what());
  } catch (const InvalidArgument& e) {
    TEVIR_THROW_UNLESS(false, "config ", where, ": ", e.what());
  }
  c.Validate();
  return c;
}

}  // namespace tevir
