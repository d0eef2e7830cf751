// SimClient against a tevir-sim bridge on a thread: reset and step, the text and overrides a
// Reset carries into the Task, the expert action in each Observation, refused commands as
// typed errors, and timeouts without a bridge.

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "clients/sim_client.h"
#include "idl/dds.h"
#include "sim_bridge/bridge_node.h"

namespace tevir::clients {
namespace {

using namespace std::chrono_literals;

class SimClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.dds = dds::TestConfig(43);
    config_.prefix = "sc";
    config_.sim.max_steps = 4;
    node_ = std::make_unique<sim::BridgeNode>(config_);
    thread_ = std::thread([this] { node_->Run(); });
    participant_ = std::make_unique<dds::Participant>(config_.dds);
  }
  void TearDown() override {
    node_->Stop();
    thread_.join();
  }

  sim::BridgeConfig config_;
  std::unique_ptr<sim::BridgeNode> node_;
  std::thread thread_;
  std::unique_ptr<dds::Participant> participant_;
};

TEST_F(SimClientTest, ResetsStepsAndCarriesTheTextIntoTheTask) {
  SimClient sim(*participant_, "sc/0", /*first_episode=*/1);
  dds::Reader<msg::Task> tasks(*participant_, dds::kTaskTopic, dds::QosProfile::kTask);
  sim.WaitForBridge(10s);
  SimResetSpec spec;
  spec.task_name = "drawer-open";
  spec.seed = 3;
  spec.text = "Close a drawer.";
  spec.overrides.has_theta = true;
  spec.overrides.theta = 0.9;
  msg::Observation o = sim.Reset(spec, 20s);
  EXPECT_EQ(o.step, 0u);
  EXPECT_EQ(o.episode, 1u);
  EXPECT_EQ(sim.episode(), 1u);
  EXPECT_EQ(o.views.size(), 3u);
  ASSERT_EQ(o.expert_action.size(), 4u);
  EXPECT_EQ(o.state.size(), 11u);

  std::vector<msg::Task> seen;
  for (int i = 0; i < 200 && seen.empty(); ++i) {
    tasks.Take(&seen);
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().text, "Close a drawer.");
  EXPECT_TRUE(seen.back().overrides.has_theta);
  EXPECT_DOUBLE_EQ(seen.back().overrides.theta, 0.9);
  EXPECT_EQ(seen.back().overrides.seed, 3u);  // the Reset's seed when the overrides have none

  for (uint32_t t = 1; t <= 4; ++t) {
    o = sim.Step(o.expert_action, 20s);
    EXPECT_EQ(o.step, t);
    EXPECT_EQ(sim.step(), t);
  }
  EXPECT_TRUE(o.last);
}

TEST_F(SimClientTest, RefusedCommandsThrowStatusErrors) {
  SimClient sim(*participant_, "sc/0");
  sim.WaitForBridge(10s);
  EXPECT_THROW(sim.Step({0, 0, 0, 0}, 1s), std::exception);  // before any Reset
  try {
    sim.Reset({"no-such-task", 0, 0, "", {}}, 20s);
    FAIL() << "an unknown task was reset";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status(), msg::Status::kBadValue);
    EXPECT_NE(e.peer_message().find("no-such-task"), std::string::npos) << e.peer_message();
  }
  sim.Reset({"button-press", 1, 0, "", {}}, 20s);
  try {
    sim.Step({0, 0, 5.0, 0}, 20s);  // out of [-1, 1]
    FAIL() << "an out-of-range action was applied";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status(), msg::Status::kBadValue);
  }
  try {
    sim.Step({0, 0}, 20s);  // two values
    FAIL() << "a two-value action was applied";
  } catch (const StatusError& e) {
    EXPECT_EQ(e.status(), msg::Status::kBadValue);
  }
  // The episode goes on after refused actions.
  EXPECT_EQ(sim.Step({0, 0, 0, 0}, 20s).step, 1u);
  // A new episode starts again at step 0 and is numbered after the last.
  const uint64_t before = sim.episode();
  EXPECT_EQ(sim.Reset({"button-press", 2, 0, "", {}}, 20s).step, 0u);
  EXPECT_EQ(sim.episode(), before + 1);
  EXPECT_EQ(sim.Step({0, 0, 0, 0}, 20s).step, 1u);
}

TEST(SimClientNoBridgeTest, TimesOut) {
  dds::DdsConfig config = dds::TestConfig(44);
  const dds::Participant participant(config);
  SimClient sim(participant, "nobody/0");
  EXPECT_THROW(sim.WaitForBridge(200ms), TimeoutError);
  EXPECT_THROW(sim.Reset({"drawer-open", 0, 0, "", {}}, 300ms), TimeoutError);
}

}  // namespace
}  // namespace tevir::clients
