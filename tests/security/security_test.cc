// DDS Security over loopback (issue 16, docs/security.md): a tevir-server with its enclave of a
// keystore made by scripts/make-keystore, and peers with good, missing and broken credentials.
// Each test checks what the peers actually received, not only a return code.

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <thread>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "base/check.h"
#include "clients/observation.h"
#include "clients/reward_client.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "idl/dds_error.h"
#include "reward_server/model/demonstration.h"
#include "tests/support/child_process.h"

namespace tevir {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr uint32_t kDomain = 37;

msg::Observation Frame(const std::string& source, uint64_t episode, uint32_t step) {
  const SyntheticScene scene(4);
  return MakeObservation(source, episode, step, SyntheticScene::views(),
                         scene.Render(scene.ExpertState(step / 10.0)));
}

void Shell(const std::string& command) { ASSERT_EQ(std::system(command.c_str()), 0) << command; }

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The keystore, a second one (another CA), and the broken enclaves, made once for the suite.
class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tevir_security_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string mk = std::string(TEVIR_SOURCE_DIR) + "/scripts/make-keystore";
    const fs::path ks = dir_ / "keystore";
    Shell(mk + " " + ks.string() + " > /dev/null");
    Shell(mk + " " + (dir_ / "other").string() + " > /dev/null");
    Shell(mk + " " + ks.string() + " --enclave worker-b --role worker > /dev/null");
    Shell(mk + " " + ks.string() + " --enclave worker-a --role worker --sources 'a-*' > /dev/null");
    Shell(mk + " " + ks.string() +
          " --enclave expired --role worker --not-after 20200101000000Z > /dev/null");
    const fs::path enclaves = ks / "enclaves";
    auto copy_worker = [&](const std::string& name) {
      fs::copy(enclaves / "worker", enclaves / name, fs::copy_options::recursive);
      return enclaves / name;
    };
    // Tampered: one topic of the signed text changed after signing.
    {
      const fs::path e = copy_worker("tampered");
      std::string p7s = ReadText(e / "permissions.p7s");
      const size_t at = p7s.find("<topic>tevir/task</topic>");
      ASSERT_NE(at, std::string::npos);
      p7s.replace(at, 25, "<topic>tevir/*</topic>   ");
      std::ofstream(e / "permissions.p7s") << p7s;
    }
    // Permissions that grant everything, signed by the identity CA (with one CA for both
    // roles, CVE-2023-24011) and by the participant's own identity key (the attack itself).
    const std::string grant_all = [&] {
      std::string xml = ReadText(enclaves / "worker" / "permissions.xml");
      const size_t from = xml.find("<publish>");
      const size_t to = xml.find("</subscribe>") + 12;
      xml.replace(from, to - from,
                  "<publish><topics><topic>*</topic></topics><partitions><partition>*"
                  "</partition></partitions></publish><subscribe><topics><topic>*</topic>"
                  "</topics><partitions><partition>*</partition></partitions></subscribe>");
      return xml;
    }();
    const std::vector<std::tuple<std::string, fs::path, fs::path>> signers = {
        {"identity-ca-signed", ks / "public" / "identity_ca.cert.pem",
         ks / "private" / "identity_ca.key.pem"},
        {"self-signed", enclaves / "worker" / "cert.pem", enclaves / "worker" / "key.pem"}};
    for (const auto& [name, signer, key] : signers) {
      const fs::path e = copy_worker(name);
      std::ofstream(e / "permissions.xml") << grant_all;
      Shell("openssl smime -sign -text -in " + (e / "permissions.xml").string() + " -out " +
            (e / "permissions.p7s").string() + " -signer " + signer.string() + " -inkey " +
            key.string());
    }
    // An identity from the other keystore's CA, with this keystore's CAs and documents.
    {
      const fs::path e = copy_worker("foreign");
      fs::copy_file(dir_ / "other" / "enclaves" / "worker" / "cert.pem", e / "cert.pem",
                    fs::copy_options::overwrite_existing);
      fs::copy_file(dir_ / "other" / "enclaves" / "worker" / "key.pem", e / "key.pem",
                    fs::copy_options::overwrite_existing);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  void SetUp() override {
    SaveDemonstration((dir_ / "demo").string(), SyntheticScene(0).ExpertDemo(12));
    tag_ = "tevir-sec-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::ofstream(dir_ / "server.yaml")
        << "server_id: secure\ndds: {domain_id: " << kDomain << ", tag: " << tag_ << "}\n"
        << "plan_source: {kind: demo, horizon: 8, demos: {default: demo}}\n"
        << "log_level: info\nheartbeat_s: 0.2\n";
    server_ = std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{TEVIR_SERVER_BIN, "serve", "--config",
                                 (dir_ / "server.yaml").string(), "--keystore",
                                 (dir_ / "keystore").string(), "--enclave", "server"},
        (dir_ / (tag_ + "-server.log")).string());
  }
  void TearDown() override { server_.reset(); }

  dds::DdsConfig Config(const std::string& enclave, const std::string& keystore = "") const {
    dds::DdsConfig c = dds::TestConfig(kDomain);
    c.tag = tag_;
    if (!enclave.empty()) {
      c.keystore = keystore.empty() ? (dir_ / "keystore").string() : keystore;
      c.enclave = enclave;
    }
    return c;
  }

  static fs::path dir_;
  std::string tag_;
  std::unique_ptr<testing::ChildProcess> server_;
};

fs::path SecurityTest::dir_;

// Takes what `reader` received for `for_ms`.
template <typename M>
std::vector<M> Drain(dds::Reader<M>& reader, std::chrono::milliseconds for_ms) {
  std::vector<M> got;
  const auto end = std::chrono::steady_clock::now() + for_ms;
  while (std::chrono::steady_clock::now() < end) {
    reader.Take(&got);
    std::this_thread::sleep_for(10ms);
  }
  return got;
}

TEST_F(SecurityTest, APermittedWorkerIsServedOverEncryptedTopics) {
  const dds::Participant worker(Config("worker"));
  clients::RewardClient client(worker, "w-1");
  client.WaitForServer(30s);
  const uint64_t ep = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  for (uint32_t s = 0; s < 3; ++s) {
    EXPECT_EQ(client.Score(Frame("w-1", ep, s), 20s).status, msg::Status::kOk) << server_->Log();
  }
}

// Scores steps 0..count-1 of (source, episode), each OK, `pause` apart.
void ScoreSteps(clients::RewardClient& client, const std::string& source, uint64_t episode,
                uint32_t count, std::chrono::milliseconds pause) {
  for (uint32_t s = 0; s < count; ++s) {
    EXPECT_EQ(client.Score(Frame(source, episode, s), 20s).status, msg::Status::kOk);
    std::this_thread::sleep_for(pause);
  }
}

// Runs tests/security/outsider in its own process against this test's server while `during`
// runs here, and returns what it printed.
std::string RunOutsider(const std::vector<std::string>& extra, const std::string& log,
                        const std::function<void()>& during) {
  std::vector<std::string> args = {TEVIR_OUTSIDER_BIN};
  args.insert(args.end(), extra.begin(), extra.end());
  testing::ChildProcess outsider(args, log);
  during();
  const std::optional<int> status = outsider.Signal(0, 30s);
  EXPECT_TRUE(status.has_value()) << "the outsider did not finish";
  return outsider.Log();
}

// A permitted worker (the test process's "worker" enclave) with an episode of `source` started,
// and beside its client a reader of that source's Rewards: what the worker actually received.
struct Victim {
  Victim(const dds::DdsConfig& config, const std::string& source)
      : participant(config),
        client(participant, source),
        rewards(participant, dds::kRewardTopic, dds::QosProfile::kReward,
                participant.PartitionsOf(source)) {
    client.WaitForServer(30s);
    episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  }
  const dds::Participant participant;
  clients::RewardClient client;
  dds::Reader<msg::Reward> rewards;
  uint64_t episode = 0;
};

// No credentials: it receives no Observation, no Reward and no heartbeat, and what it publishes
// (a Task, an Observation, a fake Reward for a permitted worker's step) reaches nobody.
TEST_F(SecurityTest, AParticipantWithoutCredentialsSeesNothingAndIsIgnored) {
  Victim w(Config("worker"), "w-2");
  clients::RewardClient& client = w.client;
  const uint64_t ep = w.episode;
  const std::string out = RunOutsider(
      {"--domain", std::to_string(kDomain), "--tag", tag_, "--victim-source", "w-2",
       "--victim-episode", std::to_string(ep), "--seconds", "5"},
      (dir_ / (tag_ + "-outsider.log")).string(), [&] { ScoreSteps(client, "w-2", ep, 6, 500ms); });
  EXPECT_NE(out.find("observations 0 rewards 0 heartbeats 0 observation_readers 0 refused -"),
            std::string::npos)
      << "the outsider saw tevir's traffic or was read:\n"
      << out;
  std::this_thread::sleep_for(500ms);
  const std::vector<msg::Reward> seen = Drain(w.rewards, 500ms);
  EXPECT_EQ(seen.size(), 6u);
  for (const msg::Reward& r : seen) {
    EXPECT_EQ(r.source, "w-2");
    EXPECT_NE(r.step, 999u) << "the worker took the outsider's fake Reward";
  }
  EXPECT_EQ(server_->Log().find("intruder"), std::string::npos)
      << "the server took the outsider's Task or Observation:\n"
      << server_->Log();
}

// A permitted worker may not publish a Reward (only the server may): the writer is refused.
TEST_F(SecurityTest, AWorkerCannotPublishRewards) {
  const dds::Participant worker(Config("worker"));
  try {
    dds::Writer<msg::Reward> w(worker, dds::kRewardTopic, dds::QosProfile::kReward);
    ADD_FAILURE() << "a worker created a Reward writer";
  } catch (const dds::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("tevir/reward"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Not Allowed By Security"), std::string::npos) << e.what();
  }
  // Nor a Plan, nor the server's heartbeat; the sim bridge's topics are the bridge's.
  EXPECT_THROW(
      dds::Writer<msg::ServerStatus>(worker, dds::kServerStatusTopic, dds::QosProfile::kStatus),
      dds::DdsError);
  EXPECT_THROW(dds::Writer<msg::Plan>(worker, dds::kPlanTopic, dds::QosProfile::kPlan),
               dds::DdsError);
  EXPECT_THROW(dds::Writer<msg::SimStatus>(worker, dds::kSimStatusTopic, dds::QosProfile::kStatus),
               dds::DdsError);
}

// The recorder reads everything and publishes nothing. (In a process of its own: Cyclone 0.10.2
// gives every secure participant of a process the first one's permissions; docs/security.md.)
TEST_F(SecurityTest, TheRecorderReadsAndPublishesNothing) {
  const dds::Participant worker(Config("worker"));
  clients::RewardClient client(worker, "w-3");
  client.WaitForServer(30s);
  const uint64_t ep = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  const std::string out = RunOutsider(
      {"--domain", std::to_string(kDomain), "--tag", tag_, "--keystore",
       (dir_ / "keystore").string(), "--enclave", "recorder", "--source", "recorder",
       "--victim-source", "w-3", "--victim-episode", std::to_string(ep), "--seconds", "6"},
      (dir_ / (tag_ + "-recorder.log")).string(), [&] {
        std::this_thread::sleep_for(2s);  // the recorder's handshakes
        for (uint32_t s = 0; s < 4; ++s) {
          EXPECT_EQ(client.Score(Frame("w-3", ep, s), 20s).status, msg::Status::kOk);
          std::this_thread::sleep_for(300ms);
        }
      });
  EXPECT_NE(out.find("rewards 4 "), std::string::npos) << "it reads the server's Rewards:\n" << out;
  EXPECT_EQ(out.find("heartbeats 0 "), std::string::npos) << out;
  EXPECT_NE(out.find("refused task,observation,reward"), std::string::npos) << out;
}

// Source partitions (docs/security.md): a worker whose enclave holds it to the sources a-* can
// make no writer in another worker's partition and cannot read every source; an Observation of
// another worker's source, written from its own partition, is answered BAD_VALUE to it alone and
// never reaches that episode, whose steps all stay OK. Its own source is served.
TEST_F(SecurityTest, AWorkerWritesAndReadsOnlyItsOwnSources) {
  Victim w(Config("worker"), "w-6");
  clients::RewardClient& client = w.client;
  const uint64_t ep = w.episode;
  const std::string out = RunOutsider(
      {"--domain", std::to_string(kDomain), "--tag", tag_, "--keystore",
       (dir_ / "keystore").string(), "--enclave", "worker-a", "--source", "a-1", "--victim-source",
       "w-6", "--victim-episode", std::to_string(ep), "--seconds", "6", "--spoof"},
      (dir_ / (tag_ + "-worker-a.log")).string(), [&] {
        std::this_thread::sleep_for(2500ms);  // after the spoofed step 0 was refused
        ScoreSteps(client, "w-6", ep, 4, 300ms);
      });
  EXPECT_NE(out.find("refused reward read_all refused victim_writers refused spoof_answers 1 "
                     "own_rewards 1"),
            std::string::npos)
      << out;
  std::this_thread::sleep_for(500ms);
  const std::vector<msg::Reward> seen = Drain(w.rewards, 500ms);
  ASSERT_EQ(seen.size(), 4u) << server_->Log();
  for (uint32_t i = 0; i < 4; ++i) {
    EXPECT_EQ(seen[i].step, i);
    EXPECT_EQ(seen[i].status, msg::Status::kOk) << seen[i].message;
  }
  EXPECT_NE(server_->Log().find("refused an Observation of source w-6 written in partition "
                                "'tevir.src.a-1'"),
            std::string::npos)
      << server_->Log();
}

// Broken credentials: each participant is refused at creation with the reason, so it never
// exists on the network; and the server goes on serving the permitted worker.
TEST_F(SecurityTest, BrokenCredentialsAreRefused) {
  for (const std::string name :
       {"tampered", "identity-ca-signed", "self-signed", "expired", "foreign"}) {
    try {
      const dds::Participant p(Config(name));
      ADD_FAILURE() << "the '" << name << "' enclave was accepted";
    } catch (const dds::DdsError& e) {
      EXPECT_NE(std::string(e.what()).find("DDS Security refused the enclave"), std::string::npos)
          << name << ": " << e.what();
      std::printf("%s: %s\n", name.c_str(), e.what());
    }
  }
  // A missing file is named before Cyclone is asked.
  try {
    const dds::Participant p(Config("no-such-enclave"));
    ADD_FAILURE() << "a missing enclave was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-enclave"), std::string::npos) << e.what();
  }
  const dds::Participant worker(Config("worker"));
  clients::RewardClient client(worker, "w-4");
  client.WaitForServer(30s);
  const uint64_t ep = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  EXPECT_EQ(client.Score(Frame("w-4", ep, 0), 20s).status, msg::Status::kOk);
}

// A participant whose whole keystore is another's (its own CAs, documents and identity) is
// created, but never completes a handshake with this keystore's peers: it sees nothing and is
// read by nobody. (Its own worker permissions refuse its Reward writer.)
TEST_F(SecurityTest, APeerOfAnotherKeystoreNeverMatches) {
  const dds::Participant worker(Config("worker"));
  clients::RewardClient client(worker, "w-5");
  client.WaitForServer(30s);  // the server is up and heard by the permitted worker
  const uint64_t ep = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
  const std::string out = RunOutsider(
      {"--domain", std::to_string(kDomain), "--tag", tag_, "--keystore", (dir_ / "other").string(),
       "--enclave", "worker", "--source", "stranger", "--victim-source", "w-5", "--victim-episode",
       std::to_string(ep), "--seconds", "5"},
      (dir_ / (tag_ + "-stranger.log")).string(), [&] { ScoreSteps(client, "w-5", ep, 6, 500ms); });
  EXPECT_NE(out.find("observations 0 rewards 0 heartbeats 0 observation_readers 0 refused reward"),
            std::string::npos)
      << out;
  EXPECT_EQ(server_->Log().find("stranger"), std::string::npos) << server_->Log();
}

// The executables refuse to start on a broken enclave, and say why.
TEST_F(SecurityTest, TheServerRefusesToStartOnABrokenEnclave) {
  testing::ChildProcess bad({TEVIR_SERVER_BIN, "serve", "--config", (dir_ / "server.yaml").string(),
                             "--keystore", (dir_ / "keystore").string(), "--enclave", "expired"},
                            (dir_ / (tag_ + "-bad.log")).string());
  const std::optional<int> status = bad.Signal(0, 20s);
  ASSERT_TRUE(status.has_value()) << "still running:\n" << bad.Log();
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) != 0);
  EXPECT_NE(bad.Log().find("DDS Security refused the enclave"), std::string::npos) << bad.Log();
}

}  // namespace
}  // namespace tevir
