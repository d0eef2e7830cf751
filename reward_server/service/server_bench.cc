#include "reward_server/service/server_bench.h"

#include <unistd.h>

#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>
#include <vector>

#include "base/check.h"
#include "idl/dds.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"
#include "reward_server/service/server_node.h"

namespace tevir {
namespace {

// The load generator: options.load_bin, else $TEVIR_LOAD_BIN, else the tevir-load beside this
// executable (build/bin/ holds both).
std::string LoadBinary(const ServerBenchOptions& options) {
  if (!options.load_bin.empty()) return options.load_bin;
  if (const char* env = std::getenv("TEVIR_LOAD_BIN"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "tevir-load" : (self.parent_path() / "tevir-load").string();
}

// Runs `argv` as a child process (stderr shared, so its progress lines show) and returns its
// exit status and what it printed on stdout.
// The child only calls async-signal-safe functions: the server's threads run while it forks.
int RunCapture(const std::vector<std::string>& argv, std::string* out) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  static const char kExecFailed[] = "tevir-server bench: cannot run tevir-load\n";
  int fds[2];
  TEVIR_THROW_UNLESS(::pipe(fds) == 0, "pipe: ", std::strerror(errno));
  const pid_t pid = ::fork();
  TEVIR_THROW_UNLESS(pid >= 0, "fork: ", std::strerror(errno));
  if (pid == 0) {
    ::dup2(fds[1], STDOUT_FILENO);
    ::close(fds[0]);
    ::close(fds[1]);
    ::execv(args[0], args.data());
    [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, kExecFailed, sizeof kExecFailed - 1);
    ::_exit(127);
  }
  ::close(fds[1]);
  char buffer[4096];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof buffer)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    out->append(buffer, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

nlohmann::json RunServerBench(const ServerBenchOptions& options) {
  TEVIR_THROW_UNLESS(options.workers >= 1 && options.workers <= 1024,
                     "--workers must be in [1, 1024]");
  TEVIR_THROW_UNLESS(options.seconds > 0, "--seconds must be > 0");
  TEVIR_THROW_UNLESS(options.episode_steps >= 2, "--steps must be >= 2");
  const std::string load_bin = LoadBinary(options);
  TEVIR_THROW_UNLESS(::access(load_bin.c_str(), X_OK) == 0, "tevir-server bench runs tevir-load, ",
                     "which is not at ", load_bin, " (build it, or set TEVIR_LOAD_BIN)");
  ServerConfig config = LoadServerConfig(options.config_path);
  // A private loopback domain and tag, so the bench never meets another server.
  config.dds = dds::TestConfig(static_cast<uint32_t>(200 + ::getpid() % 30));
  config.dds.tag = "tevir-bench-" + std::to_string(::getpid());
  config.max_episodes = std::max(config.max_episodes, 2 * options.workers);
  config.log_level = "warn";
  std::vector<std::string> argv = {load_bin,
                                   "--domain",
                                   std::to_string(config.dds.domain_id),
                                   "--tag",
                                   config.dds.tag,
                                   "--workers",
                                   std::to_string(options.workers),
                                   "--seconds",
                                   std::to_string(options.seconds),
                                   "--steps",
                                   std::to_string(options.episode_steps),
                                   "--encoding",
                                   options.encoding,
                                   "--rate",
                                   std::to_string(options.rate_hz),
                                   "--prefix",
                                   "bench",
                                   "--json"};
  if (options.read_plans) argv.push_back("--read-plans");
  if (!options.keystore.empty()) {
    // The server and the load generator both take the keystore's bench enclave.
    config.dds.keystore = options.keystore;
    config.dds.enclave = "bench";
    argv.insert(argv.end(), {"--keystore", options.keystore, "--enclave", "bench"});
  }
  ServerNode node(config, MakeServerModels(config));
  std::thread server([&node] { node.Run(); });
  std::string out;
  int rc = 0;
  try {
    rc = RunCapture(argv, &out);
  } catch (...) {
    node.Stop();
    server.join();
    throw;
  }
  node.Stop();
  server.join();
  const size_t brace = out.find('{');
  const nlohmann::json load = brace == std::string::npos
                                  ? nlohmann::json()
                                  : nlohmann::json::parse(out.substr(brace), nullptr, false);
  TEVIR_THROW_UNLESS(load.is_object() && (rc == 0 || rc == 4), "tevir-load failed (exit status ",
                     rc, ")", out.empty() ? std::string() : ": " + out);
  int64_t errors = load["lost"].get<int64_t>();
  for (const auto& [name, n] : load["errors"].items()) errors += n.get<int64_t>();
  nlohmann::json r = load;
  r["config"] = options.config_path;
  r["server_workers"] = config.workers;
  r["plan_workers"] = config.plan_workers;
  r["security"] = options.keystore.empty() ? "off" : options.keystore;
  r["load"] = load_bin;
  r["error_counts"] = load["errors"];
  r["errors"] = errors;  // every status but OK and BUSY, and every step never answered
  r["rss_mb"] = load["server"]["rss_mb_max"];
  return r;
}

}  // namespace tevir
