#include "clients/bag/relabel_server.h"

#include <unistd.h>

#include <filesystem>

#include "base/check.h"

namespace tevir::bag {

RelabelServer::RelabelServer(const RelabelServerOptions& options) : dds_(options.dds) {
  if (options.connect) return;
  TEVIR_THROW_UNLESS(!options.config.empty(),
                     "relabel needs --config (a server of its own) or --connect (a running one)");
  dds_.domain_id = 60 + static_cast<uint32_t>(::getpid() % 80);
  dds_.tag = "tevir-bag-relabel-" + std::to_string(::getpid());
  dds_.interface = "lo";
  log_dir_ = options.log_dir;
  const std::string bin =
      options.server_bin.empty() ? clients::ExecutableDir() + "/tevir-server" : options.server_bin;
  args_ = {
      bin,     "serve",  "--config",    options.config, "--domain", std::to_string(dds_.domain_id),
      "--tag", dds_.tag, "--log-level", "warn"};
  if (!options.bundle.empty()) {
    args_.push_back("--bundle");
    args_.push_back(options.bundle);
  }
}

void RelabelServer::Launch() {
  if (args_.empty() || child_) return;
  std::filesystem::create_directories(log_dir_);
  Start();
}

RelabelServer::~RelabelServer() = default;

void RelabelServer::Start() {
  child_ = std::make_unique<clients::ChildPeer>(
      args_,
      log_dir_ + "/tevir-server" + (starts_ > 0 ? "-" + std::to_string(starts_) : "") + ".log");
  ++starts_;
}

void RelabelServer::RestartIfExited() {
  if (!child_ || child_->Running()) return;
  TEVIR_THROW_UNLESS(starts_ < 4, "tevir-server exited ", starts_, " times; its log ends:\n",
                     child_->LogTail());
  Start();
}

std::string RelabelSourcePrefix(const std::string& kind) {
  char host[64] = {};
  ::gethostname(host, sizeof(host) - 1);
  return kind + "-" + host + "-" + std::to_string(::getpid());
}

}  // namespace tevir::bag
