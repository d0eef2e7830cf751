#include "sim_bridge/bridge_node.h"

#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "idl/dds.h"

namespace tevir::sim {
namespace {

using namespace std::chrono_literals;
using msg::Status;

// A bridge with two environments in a thread, and a client on the same loopback domain.
class BridgeNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.dds = dds::TestConfig(31);
    config_.envs = 2;
    config_.prefix = "bt";
    config_.sim.max_steps = 5;
    node_ = std::make_unique<BridgeNode>(config_);
    thread_ = std::thread([this] { node_->Run(); });
    participant_ = std::make_unique<dds::Participant>(config_.dds);
    resets_ = std::make_unique<dds::Writer<msg::Reset>>(*participant_, dds::kResetTopic,
                                                        dds::QosProfile::kCommand);
    actions_ = std::make_unique<dds::Writer<msg::Action>>(*participant_, dds::kActionTopic,
                                                          dds::QosProfile::kCommand);
    obs_ = std::make_unique<dds::Reader<msg::Observation>>(*participant_, dds::kObservationTopic,
                                                           dds::QosProfile::kObservation);
    tasks_ = std::make_unique<dds::Reader<msg::Task>>(*participant_, dds::kTaskTopic,
                                                      dds::QosProfile::kTask);
    status_ = std::make_unique<dds::Reader<msg::SimStatus>>(*participant_, dds::kSimStatusTopic,
                                                            dds::QosProfile::kCommand);
    ASSERT_TRUE(resets_->WaitForReaders(1, 10s));
    ASSERT_TRUE(actions_->WaitForReaders(1, 10s));
    ASSERT_TRUE(obs_->WaitForWriters(1, 10s));
    ASSERT_TRUE(status_->WaitForWriters(1, 10s));
  }
  void TearDown() override {
    node_->Stop();
    thread_.join();
  }

  template <typename M>
  std::vector<M> Wait(dds::Reader<M>& reader, size_t n, std::chrono::milliseconds timeout = 20s) {
    std::vector<M> out;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
      if (reader.Take(&out) == 0) std::this_thread::sleep_for(2ms);
    }
    return out;
  }

  void Reset(const std::string& source, uint64_t episode, const std::string& task = "drawer-open") {
    resets_->Write(msg::Reset{source, episode, task, 3, 0, msg::NowNs(), "", {}});
  }
  void Act(const std::string& source, uint64_t episode, uint32_t step,
           std::vector<double> values = {0.1, 0.0, -0.1, -1.0}) {
    actions_->Write(msg::Action{source, episode, step, std::move(values), msg::NowNs()});
  }

  BridgeConfig config_;
  std::unique_ptr<BridgeNode> node_;
  std::thread thread_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<msg::Reset>> resets_;
  std::unique_ptr<dds::Writer<msg::Action>> actions_;
  std::unique_ptr<dds::Reader<msg::Observation>> obs_;
  std::unique_ptr<dds::Reader<msg::Task>> tasks_;
  std::unique_ptr<dds::Reader<msg::SimStatus>> status_;
};

// Reset → Task + Observation (step 0); Action → Observation (step 1) ... the last one flagged.
TEST_F(BridgeNodeTest, ResetActionRoundTrip) {
  EXPECT_EQ(node_->sources(), (std::vector<std::string>{"bt/0", "bt/1"}));
  Reset("bt/0", 7);
  auto obs = Wait(*obs_, 1);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_EQ(obs[0].source, "bt/0");
  EXPECT_EQ(obs[0].episode, 7u);
  EXPECT_EQ(obs[0].step, 0u);
  ASSERT_EQ(obs[0].views.size(), 3u);
  EXPECT_EQ(obs[0].views[0].name, "left");
  EXPECT_EQ(obs[0].views[2].name, "close");
  EXPECT_EQ(obs[0].views[1].data.size(), 64u * 64u * 3u);
  EXPECT_TRUE(obs[0].has_sparse);
  EXPECT_EQ(obs[0].state.size(), 11u);
  const auto tasks = Wait(*tasks_, 1);
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_EQ(tasks[0].text, "Open a drawer.");
  EXPECT_EQ(tasks[0].task_name, "drawer-open");
  for (uint32_t s = 1; s <= 5; ++s) Act("bt/0", 7, s);
  obs = Wait(*obs_, 5);
  ASSERT_EQ(obs.size(), 5u);
  for (uint32_t s = 1; s <= 5; ++s) EXPECT_EQ(obs[s - 1].step, s);
  EXPECT_TRUE(obs[4].last);
  EXPECT_NE(obs[0].state, obs[4].state);  // the hand moved
}

// Every invalid command is answered on SimStatus, and the bridge keeps serving. Commands go
// one at a time (each answer awaited), so that no two Resets are coalesced.
TEST_F(BridgeNodeTest, InvalidInputAnswered) {
  auto expect = [this](Status status, const std::string& text, const char* command) {
    const auto st = Wait(*status_, 1);
    ASSERT_EQ(st.size(), 1u) << "no answer, expected " << msg::StatusName(status);
    EXPECT_EQ(st[0].status, status) << st[0].message;
    EXPECT_NE(st[0].message.find(text), std::string::npos) << st[0].message;
    EXPECT_EQ(st[0].command, command);
  };
  Reset("bt/1", 1, "no-such-task");
  expect(Status::kBadValue, "unknown task", "reset");
  Act("bt/1", 1, 1);
  expect(Status::kUnknownEpisode, "Reset first", "action");
  Reset("bt/1", 2);
  ASSERT_EQ(Wait(*obs_, 1).size(), 1u);
  Act("bt/1", 2, 1, {NAN, 0, 0, 0});
  expect(Status::kBadValue, "action[0]", "action");
  Act("bt/1", 2, 1, {0, 2.0, 0, 0});
  expect(Status::kBadValue, "[-1, 1]", "action");
  Act("bt/1", 2, 1, {0, 0, 0});
  expect(Status::kBadValue, "4 values", "action");
  Act("bt/1", 2, 5);
  expect(Status::kStepOutOfOrder, "expected step 1", "action");
  Act("bt/1", 9, 1);
  expect(Status::kUnknownEpisode, "no running episode 9", "action");
  Reset("bt/9", 1);
  expect(Status::kUnknownEpisode, "no environment 'bt/9'", "reset");
  // Still serving: the valid next step works.
  Act("bt/1", 2, 1);
  const auto obs = Wait(*obs_, 1);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_EQ(obs[0].step, 1u);
}

// A storm of Resets: each is answered (an Observation for those that ran, BUSY "superseded"
// for the rest), the newest always runs, and the bridge then serves normally.
TEST_F(BridgeNodeTest, ResetStorm) {
  constexpr int kResets = 40;
  for (int i = 0; i < kResets; ++i) Reset("bt/0", 100 + static_cast<uint64_t>(i));
  size_t answered = 0;
  std::vector<msg::Observation> obs;
  std::vector<msg::SimStatus> st;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (answered < static_cast<size_t>(kResets) && std::chrono::steady_clock::now() < deadline) {
    obs_->Take(&obs);
    status_->Take(&st);
    answered = obs.size() + st.size();
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_EQ(answered, static_cast<size_t>(kResets));
  for (const auto& s : st) EXPECT_EQ(s.status, Status::kBusy);
  ASSERT_FALSE(obs.empty());
  EXPECT_EQ(obs.back().episode, 100u + kResets - 1);
  Act("bt/0", 100 + kResets - 1, 1);
  ASSERT_EQ(Wait(*obs_, 1).size(), 1u);
}

// Two bridges (as two processes would be) on one domain, told apart by their source prefix:
// each answers only its own sources.
TEST_F(BridgeNodeTest, BridgesShareADomainBySource) {
  BridgeConfig other = config_;
  other.prefix = "other";
  other.envs = 1;
  BridgeNode second(other);
  std::thread second_thread([&second] { second.Run(); });
  ASSERT_TRUE(resets_->WaitForReaders(2, 10s));
  Reset("other/0", 1, "window-open");
  Reset("bt/1", 2, "door-open");
  auto obs = Wait(*obs_, 2);
  ASSERT_EQ(obs.size(), 2u);
  std::map<std::string, uint64_t> by_source;
  for (const auto& o : obs) by_source[o.source] = o.episode;
  EXPECT_EQ(by_source["other/0"], 1u);
  EXPECT_EQ(by_source["bt/1"], 2u);
  // No bridge claims the other's sources, so nothing else is published.
  std::this_thread::sleep_for(200ms);
  std::vector<msg::SimStatus> st;
  status_->Take(&st);
  EXPECT_TRUE(st.empty());
  obs_->Take(&obs);
  EXPECT_EQ(obs.size(), 2u);
  second.Stop();
  second_thread.join();
}

}  // namespace
}  // namespace tevir::sim
