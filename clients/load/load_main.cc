// tevir-load: plays N workers' episodes against a running tevir-server over DDS and prints
// steps/s, latency percentiles, first-step (plan) latency, BUSY and error counts, and the
// server's CPU and memory from its ServerStatus (docs/BENCHMARKS.md, "Reward service").
//
//   tevir-load --domain 0 --workers 8 --seconds 20 --steps 150 [--encoding raw|png|jpeg]
//              [--rate HZ | --think-ms MS] [--demo DIR] [--read-plans] [--out FILE.json] [--json]
//
// Exit status: 0 when every observation was answered (BUSY and error statuses are answers),
// 1 for bad options, 3 when no server was heard, 4 when observations were lost.

#include <cstdio>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>

#include "clients/client_errors.h"
#include "clients/load/load_generator.h"
#include "idl/dds.h"

int main(int argc, char** argv) {
  using namespace tevir;
  CLI::App app{"tevir-load: N workers' episodes against a running tevir-server"};
  clients::LoadOptions o;
  dds::DdsConfig dds;
  std::string out;
  bool json = false;
  app.add_option("--domain", dds.domain_id, "DDS domain id");
  app.add_option("--tag", dds.tag, "DDS discovery tag (must match the server's)");
  app.add_option("--interface", dds.interface, "network interface or address (default lo)");
  app.add_option("--keystore", dds.keystore, "DDS Security keystore (docs/security.md)");
  app.add_option("--enclave", dds.enclave, "this client's enclave in the keystore");
  app.add_option("--workers", o.workers, "workers, each its own source")
      ->check(CLI::Range(1, 1024));
  app.add_option("--seconds", o.seconds,
                 "how long new steps start (each worker plays at least "
                 "one whole episode)");
  app.add_option("--steps", o.episode_steps, "steps per episode")->check(CLI::Range(2, 100000));
  app.add_option("--encoding", o.encoding, "views as raw RGB8, png or jpeg")
      ->check(CLI::IsMember({"raw", "png", "jpeg"}));
  app.add_option("--rate", o.rate_hz, "open loop: steps per second per worker (0: lockstep)");
  app.add_option("--think-ms", o.think_ms,
                 "lockstep: ms a worker waits after each answer (its own sim step and policy)");
  app.add_option("--demo", o.demo_dir,
                 "play this demonstration folder's recorded frames (tevir-sim collect)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--scene-seed", o.scene_seed, "the synthetic scene drawn (without --demo)");
  app.add_option("--task", o.task, "the Tasks' task name");
  app.add_option("--text", o.text, "the Tasks' instruction");
  app.add_option("--prefix", o.source_prefix, "sources are PREFIX/0, PREFIX/1, ...");
  app.add_option("--timeout", o.timeout_s, "seconds after which an unanswered step is lost");
  app.add_option("--busy-retries", o.busy_retries, "lockstep: resends of a step answered BUSY");
  app.add_option("--server-wait", o.server_wait_s, "seconds to wait for a server's heartbeat");
  app.add_flag("--read-plans", o.read_plans,
               "read the Plans (plan_ms), as a viewer would; without it the server makes no plan "
               "images, as for RL workers");
  app.add_option("--out", out, "write the figures to this JSON file");
  app.add_flag("--json", json, "print the figures as JSON (no progress lines)");
  CLI11_PARSE(app, argc, argv);
  if (json) o.progress = false;

  try {
    dds::Participant participant(dds);
    const nlohmann::json f = clients::RunLoad(participant, o);
    if (!out.empty()) {
      std::ofstream file(out);
      file << f.dump(2) << "\n";
      if (!file) {
        std::cerr << "tevir-load: cannot write " << out << "\n";
        return 1;
      }
    }
    if (json) {
      std::cout << f.dump(2) << "\n";
    } else {
      std::cout << clients::LoadSummary(f) << "\n";
    }
    return f["lost"].get<int64_t>() == 0 ? 0 : 4;
  } catch (const clients::TimeoutError& e) {
    std::cerr << "tevir-load: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "tevir-load: " << e.what() << "\n";
    return 1;
  }
}
