// tevir-server: the TeViR reward daemon, and its offline scoring command.
//
//   tevir-server serve --config FILE     serve rewards over DDS until SIGINT/SIGTERM
//   tevir-server score FILE              score a trajectory of embeddings (JSON) offline

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>

#include <fstream>
#include <iostream>
#include <thread>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "reward_server/core/check.h"
#include "reward_server/service/score.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_node.h"

namespace {

int g_signal_pipe[2] = {-1, -1};

void OnSignal(int sig) {
  const int saved_errno = errno;
  const unsigned char byte = static_cast<unsigned char>(sig);
  [[maybe_unused]] const ssize_t n = write(g_signal_pipe[1], &byte, 1);
  errno = saved_errno;
}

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

  // The signal handler only writes the signal number to a pipe (async-signal-safe); a thread
  // of ours reads it and stops the node. Libraries may own threads that were started before
  // main, so masking signals is not enough.
  TEVIR_THROW_UNLESS(pipe(g_signal_pipe) == 0, "cannot create the signal pipe");
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  tevir::ServerNode node(config);
  // The signal thread: the first signal stops the node, a second one exits at once; byte 0
  // (written by the guard below when Run returns, normally or by exception) ends the thread.
  std::thread signal_thread([&node] {
    int signals = 0;
    for (;;) {
      unsigned char sig = 0;
      const ssize_t n = read(g_signal_pipe[0], &sig, 1);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0 || sig == 0) return;
      if (++signals == 1) {
        spdlog::info("signal {} received: stopping (again to exit at once)", static_cast<int>(sig));
        node.Stop();
      } else {
        spdlog::warn("second signal: exiting without answering queued observations");
        std::_Exit(1);
      }
    }
  });
  struct JoinGuard {
    std::thread& thread;
    ~JoinGuard() {
      const unsigned char done = 0;
      [[maybe_unused]] const ssize_t n = write(g_signal_pipe[1], &done, 1);
      thread.join();
    }
  } guard{signal_thread};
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
