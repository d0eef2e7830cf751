// Example: an RL worker's loop with SimClient and RewardClient.
//
//   sim_episode [--domain D] [--tag T] [--task drawer-open] [--seed 0]
//
// Resets an environment of a running `tevir-sim serve` (source sim/0), steps it with the
// scripted expert's action that the sim publishes in each Observation (your policy goes
// there), and gets every step's TeViR reward from `tevir-server serve`, which reads the Task
// and Observations the bridge publishes. Errors of either peer arrive as typed exceptions.

#include <chrono>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "clients/reward_client.h"
#include "clients/sim_client.h"

int main(int argc, char** argv) {
  CLI::App app{"one sim episode with TeViR rewards"};
  tevir::dds::DdsConfig dds;
  std::string task = "drawer-open";
  uint64_t seed = 0;
  app.add_option("--domain", dds.domain_id, "DDS domain id");
  app.add_option("--tag", dds.tag, "DDS discovery tag");
  app.add_option("--task", task, "task name (docs/sim.md)");
  app.add_option("--seed", seed, "sim seed");
  CLI11_PARSE(app, argc, argv);
  using std::chrono::milliseconds;
  try {
    const tevir::dds::Participant participant(dds);
    tevir::clients::SimClient sim(participant, "sim/0");
    tevir::clients::RewardClient rewards(participant, "sim-episode-example");
    sim.WaitForBridge(milliseconds(10000));
    rewards.WaitForServer(milliseconds(10000));

    tevir::msg::Observation obs =
        sim.Reset({task, seed, /*max_steps=*/0, "", {}}, milliseconds(10000));
    double sum = 0.0;
    while (true) {
      // The server answers every observation the bridge publishes; ask for this one.
      const tevir::msg::Reward r =
          rewards.Expect(obs.source, obs.episode, obs.step, milliseconds(10000)).get();
      sum += r.total;
      std::printf("step %3u  r %.4f  M %u  success %d\n", obs.step, r.total, r.m,
                  obs.sparse_reward > 0.5 ? 1 : 0);
      if (obs.last) break;
      obs = sim.Step(obs.expert_action, milliseconds(10000));
    }
    std::printf("return %.4f over %u steps\n", sum, obs.step + 1);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim_episode: %s\n", e.what());
    return 1;
  }
}
