// tevir-server: the TeViR reward daemon, and its offline scoring command.
//
//   tevir-server serve --config FILE     serve rewards over DDS until SIGINT/SIGTERM
//   tevir-server score FILE              score a trajectory of embeddings (JSON) offline

#include <fstream>
#include <iostream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "idl/stop_signals.h"
#include "reward_server/core/check.h"
#include "reward_server/service/score.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"
#include "reward_server/service/server_node.h"

namespace {

int Score(const std::string& path) {
  nlohmann::json input;
  try {
    std::ifstream in(path);
    TEVIR_THROW_UNLESS(in.good(), "cannot open '", path, "'");
    in >> input;
  } catch (const nlohmann::json::exception& e) {
    std::cerr << "tevir-server score: '" << path << "' is not valid JSON: " << e.what() << "\n";
    return 2;
  }
  try {
    std::cout << tevir::ScoreTrajectory(input).dump(2) << "\n";
  } catch (const tevir::InvalidArgument& e) {
    std::cerr << "tevir-server score: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

int Serve(const std::string& config_path, const std::string& log_level) {
  tevir::ServerConfig config;
  if (!config_path.empty()) config = tevir::LoadServerConfig(config_path);
  config.Validate();
  spdlog::set_level(spdlog::level::from_str(log_level.empty() ? config.log_level : log_level));

  tevir::ServerNode node(config, tevir::MakeServerModels(config));
  const tevir::StopSignals signals([&node] { node.Stop(); });
  node.Run();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-server: the TeViR reward service"};
  app.require_subcommand(1);
  std::string config_path;
  std::string log_level;
  CLI::App* serve = app.add_subcommand("serve", "serve rewards over DDS until SIGINT/SIGTERM");
  serve->add_option("-c,--config", config_path, "YAML config file (docs/operations.md)")
      ->check(CLI::ExistingFile);
  serve->add_option("--log-level", log_level, "trace, debug, info, warn, error (overrides config)");
  std::string score_file;
  CLI::App* score = app.add_subcommand("score", "score a JSON trajectory of embeddings offline");
  score->add_option("file", score_file, "input JSON (docs/reward.md)")->required();
  CLI11_PARSE(app, argc, argv);

  try {
    if (*score) return Score(score_file);
    return Serve(config_path, log_level);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
