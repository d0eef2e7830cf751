// The whole cell on loopback: a rendered sim episode played as three ROS 2 cameras (30, 25 and
// 15 Hz; 640x480 bgr8, 320x240 JPEG, 64x64 rgb8), the cell and a tevir-server with the shipped
// model score it, and the rewards come back on the ROS-named topics, one per synchronised set.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/bag/cell_relabeler.h"
#include "clients/bag/rosbag2/rosbag2_bag.h"
#include "clients/cell/camera_player.h"
#include "clients/cell/cell.h"
#include "clients/cell/cell_config.h"
#include "clients/cell/frame_convert.h"
#include "clients/observation.h"
#include "clients/reward_client.h"
#include "idl/ros2/ros2_topic.h"
#include "sim_bridge/renderer.h"
#include "sim_bridge/sim_env.h"
#include "tests/support/child_process.h"

namespace tevir::cell {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;

constexpr double kStepHz = 15.0;
constexpr int kSteps = 30;
constexpr uint64_t kPlanSeed = 42;
constexpr int64_t kT0 = 100'000'000'000;  // stamps of a played episode start here

// The address sanitizer build: the cell (in this process) and the server are several times
// slower there, and the cell loses camera frames as any overloaded cell would.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The three cameras of the issue, showing the views left, top and close.
std::vector<PlayedCamera> Cameras() {
  std::vector<PlayedCamera> c(3);
  c[0] = {"/cam_left/image_raw", 0, 30.0, 640, 480, "bgr8"};
  c[1] = {"/cam_top/image_raw/compressed", 1, 25.0, 320, 240, "jpeg"};
  c[2] = {"/wrist/image_raw", 2, 15.0, 64, 64, "rgb8"};
  return c;
}

class CellTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("tevir_cell_" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    dds_ = new dds::DdsConfig(dds::TestConfig(73));
    server_ = new testing::ChildProcess(
        {TEVIR_SERVER_BIN, "serve", "--config",
         std::string(TEVIR_SOURCE_DIR) + "/reward_server/config/default.yaml", "--domain",
         std::to_string(dds_->domain_id), "--tag", dds_->tag, "--log-level", "warn"},
        (*dir_ / "server.log").string());
    // An expert episode of drawer-open, rendered as the sim bridge renders it.
    episode_ = new std::vector<std::vector<RgbImage>>();
    sim::SimEnv env("drawer-open");
    env.Reset(1000);
    sim::Renderer renderer(env.model(), 64, 64, {"left", "top", "close"});
    for (int s = 0; s < kSteps; ++s) {
      episode_->push_back(renderer.Render(env.model(), env.data()));
      env.Step(env.ExpertAction());
    }
  }
  static void TearDownTestSuite() {
    delete server_;
    delete episode_;
    delete dds_;
    if (getenv("TEVIR_KEEP") == nullptr) fs::remove_all(*dir_);
    delete dir_;
  }

  void SetUp() override { participant_ = std::make_unique<dds::Participant>(*dds_); }

  CellConfig Config(const std::string& source) const {
    CellConfig c = ParseCellConfig(
        "task: drawer-open\ntext: \"Open a drawer.\"\nplan_seed: 42\n"
        "views:\n  left: /cam_left/image_raw\n  top: /cam_top/image_raw/compressed\n"
        "  close: /wrist/image_raw\n");
    c.source = source;
    c.ros_dds = *dds_;
    c.tevir_dds = *dds_;
    c.status_period_s = 0.2;
    return c;
  }

  // Starts `cell` on a thread and waits until it serves.
  std::thread Start(Cell& cell, std::atomic<bool>& stop) {
    std::thread t([&cell, &stop] { cell.Run(stop); });
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!cell.Status()["serving"].get<bool>() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(20ms);
    }
    EXPECT_TRUE(cell.Status()["serving"].get<bool>()) << server_->Log();
    return t;
  }

  static fs::path* dir_;
  static dds::DdsConfig* dds_;
  static testing::ChildProcess* server_;
  static std::vector<std::vector<RgbImage>>* episode_;
  std::unique_ptr<dds::Participant> participant_;
};

fs::path* CellTest::dir_ = nullptr;
dds::DdsConfig* CellTest::dds_ = nullptr;
testing::ChildProcess* CellTest::server_ = nullptr;
std::vector<std::vector<RgbImage>>* CellTest::episode_ = nullptr;

// The episode step a set shows, from its stamp: the player shows step round(t * 15 Hz).
int ShownStep(const ros2::TevirReward& r) {
  return static_cast<int>(std::lround((r.header.stamp.ToNs() - kT0) / 1e9 * kStepHz));
}

// Observations the cell sent whose answer (a reward, an error or a timeout) has come back.
int64_t Answered(const json& status) {
  int64_t n = status["rewards_ok"].get<int64_t>();
  for (const auto& [name, count] : status["errors"].items()) n += count.get<int64_t>();
  return n;
}

// Waits until every observation `cell` sent has its answer. The tests count sets by what was
// sent and rewards by their stamps, never by a fixed window after sending: a plan takes
// 0.2-0.5 s here but about 2 s in the sanitizer build, and each episode's first rewards wait
// for it.
void WaitUntilAnswered(const Cell& cell) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  json s = cell.Status();
  while (Answered(s) < s["sent"].get<int64_t>() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(20ms);
    s = cell.Status();
  }
  EXPECT_EQ(Answered(s), s["sent"].get<int64_t>()) << s.dump(2);
  std::this_thread::sleep_for(300ms);  // the last rewards reach the test's reader
}

TEST_F(CellTest, ThreeCamerasScoreAsTheSameEpisodeSentAsObservations) {
  Cell cell(Config("cell-a"));
  std::atomic<bool> stop{false};
  std::thread run = Start(cell, stop);
  ros2::Subscription<ros2::TevirReward> rewards(*participant_, "/tevir/reward",
                                                ros2::Qos::kDefault);
  ros2::Subscription<ros2::Float32> totals(*participant_, "/tevir/reward_total",
                                           ros2::Qos::kDefault);
  ASSERT_TRUE(rewards.WaitForPublishers(1, 10s));
  ASSERT_TRUE(totals.WaitForPublishers(1, 10s));
  CameraPlayer player(*participant_, Cameras(), *episode_, kStepHz);
  ASSERT_TRUE(player.WaitForSubscribers(1, 10s));
  // The readers keep ROS's default depth (10): take while the episode plays.
  std::vector<ros2::TevirReward> got;
  std::vector<ros2::Float32> got_totals;
  std::atomic<bool> listening{true};
  std::thread listener([&] {
    while (listening) {
      const size_t n = rewards.Take(&got) + totals.Take(&got_totals);
      if (n == 0) std::this_thread::sleep_for(1ms);
    }
  });
  player.Play(kT0);
  std::this_thread::sleep_for(300ms);  // the synchroniser lets go of the last set
  WaitUntilAnswered(cell);
  listening = false;
  listener.join();
  stop = true;
  run.join();
  const json status = cell.Status();

  // One reward per synchronised set, steps 0, 1, ... in order, every one OK, stamped with its
  // set's newest frame; each set shows one episode step (the cameras' frames agree). Every
  // step but at most one forms a set; in the sanitizer build at least half of them do, in
  // order (the test then checks the sets that formed).
  ASSERT_GE(got.size(), kSanitized ? kSteps / 2u : kSteps - 1u) << status.dump(2);
  EXPECT_EQ(static_cast<int64_t>(got.size()), status["sets"].get<int64_t>()) << status.dump(2);
  std::vector<int> shown;
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].step, i);
    EXPECT_EQ(got[i].status, 0) << got[i].message;
    EXPECT_EQ(got[i].source, "cell-a");
    EXPECT_EQ(got[i].episode, got[0].episode);
    EXPECT_EQ(got[i].header.frame_id, "tevir_cell");
    shown.push_back(ShownStep(got[i]));
    if (kSanitized) {
      EXPECT_TRUE(i == 0 ? shown.back() >= 0 : shown.back() > shown[i - 1])
          << "set " << i << " shows step " << shown.back();
      EXPECT_LT(shown.back(), kSteps);
    } else {
      EXPECT_EQ(shown.back(), static_cast<int>(i)) << "set " << i << " shows another step";
    }
  }
  ASSERT_EQ(got_totals.size(), got.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got_totals[i].data, static_cast<float>(got[i].total));
  }
  for (const json& cam : status["cameras"]) EXPECT_EQ(cam["bad_layout"].get<int64_t>(), 0);

  // The same steps sent as tevir Observations of the original 64x64 views.
  clients::RewardClient client(*participant_, "reference");
  client.WaitForServer(10s);
  clients::EpisodeSpec spec{"drawer-open", "Open a drawer.", {}};
  spec.overrides.seed = kPlanSeed;
  const uint64_t ep = client.StartEpisode(spec);
  double max_diff = 0.0, sum_diff = 0.0, max_dist_diff = 0.0;
  int m_differs = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const msg::Reward r = client.Score(
        MakeObservation("reference", ep, static_cast<uint32_t>(i), {"left", "top", "close"},
                        (*episode_)[static_cast<size_t>(shown[i])]),
        30s);
    const double d = std::abs(r.total - got[i].total);
    max_diff = std::max(max_diff, d);
    sum_diff += d;
    max_dist_diff = std::max(max_dist_diff, std::abs(r.dist - got[i].dist));
    // dist is a mean cosine similarity of latents: views off by ~2-3 of 255 per pixel (resize,
    // JPEG; printed below) move it by ~0.015 at most (measured). 0.05 leaves a margin of 3. A
    // frame unlocked one step earlier or later changes prog, so total is compared where M
    // agrees, and M may disagree by one frame on at most two steps.
    EXPECT_NEAR(got[i].dist, r.dist, 0.05) << "step " << i;
    if (got[i].m == r.m) {
      EXPECT_NEAR(got[i].total, r.total, 0.05) << "step " << i;
    } else {
      ++m_differs;
      EXPECT_LE(std::abs(static_cast<int>(got[i].m) - static_cast<int>(r.m)), 1) << "step " << i;
    }
  }
  client.EndEpisode(ep);
  EXPECT_LE(m_differs, 2);
  // What resizing and JPEG did to the views the cell sent, as mean absolute pixel error.
  std::vector<double> pixel_error(3, 0.0);
  {
    CellConfig c = Config("x");
    ros2::CompressedImage jpeg;
    for (const std::vector<RgbImage>& views : *episode_) {
      const RgbImage left =
          FitImage(EmbedView(views[0], 640, 480), 64, 64, c.resize, c.interpolation);
      const RgbImage top =
          FitImage(EmbedView(views[1], 320, 240), 64, 64, c.resize, c.interpolation);
      for (size_t k = 0; k < left.pixels.size(); ++k) {
        pixel_error[0] += std::abs(left.pixels[k] - views[0].pixels[k]);
        pixel_error[1] += std::abs(top.pixels[k] - views[1].pixels[k]);
      }
    }
    for (double& e : pixel_error) e /= kSteps * 64.0 * 64 * 3;
  }
  std::printf(
      "cell vs observations over %zu steps: |total| diff max %.4f mean %.4f, |dist| max "
      "%.4f, M differs on %d; resize pixel error left %.2f top %.2f (before JPEG) close %.2f\n",
      got.size(), max_diff, sum_diff / got.size(), max_dist_diff, m_differs, pixel_error[0],
      pixel_error[1], pixel_error[2]);
}

TEST_F(CellTest, BadFramesAndAStoppedCameraAreReportedAndNeverStopTheCell) {
  Cell cell(Config("cell-b"));
  std::atomic<bool> stop{false};
  std::thread run = Start(cell, stop);
  ros2::Subscription<ros2::TevirReward> rewards(*participant_, "/tevir/reward",
                                                ros2::Qos::kDefault);
  ros2::Subscription<ros2::String> status(*participant_, "/tevir/cell_status", ros2::Qos::kDefault);
  ASSERT_TRUE(rewards.WaitForPublishers(1, 10s));
  ASSERT_TRUE(status.WaitForPublishers(1, 10s));
  CameraPlayer player(*participant_, Cameras(), *episode_, kStepHz);
  ros2::Publisher<ros2::CompressedImage> bad_jpeg(*participant_, "/cam_top/image_raw/compressed",
                                                  ros2::Qos::kSensorData);
  ros2::Publisher<ros2::Image> bad_raw(*participant_, "/cam_left/image_raw",
                                       ros2::Qos::kSensorData);
  ASSERT_TRUE(player.WaitForSubscribers(1, 10s));
  ASSERT_TRUE(bad_jpeg.WaitForSubscribers(1, 10s));
  ASSERT_TRUE(bad_raw.WaitForSubscribers(1, 10s));

  // Everything the cell publishes (statuses with their arrival times), on a thread of its own.
  std::vector<ros2::TevirReward> got;
  std::vector<json> statuses;
  std::vector<int64_t> status_at;
  std::mutex mu;
  std::atomic<bool> listening{true};
  std::thread listener([&] {
    std::vector<ros2::TevirReward> r;
    std::vector<ros2::String> st;
    while (listening) {
      r.clear(), st.clear();
      rewards.Take(&r);
      status.Take(&st);
      const int64_t now = SteadyNs();
      std::lock_guard<std::mutex> lock(mu);
      for (auto& x : r) got.push_back(x);
      for (auto& x : st) statuses.push_back(json::parse(x.data)), status_at.push_back(now);
      if (r.empty() && st.empty()) std::this_thread::sleep_for(1ms);
    }
  });

  // 1 s of good frames, then undecodable JPEGs and Images with a wrong step: three of each,
  // since a best-effort frame may be lost on a loaded machine as a camera's would be.
  const std::vector<PlayedFrame> part1 = player.Play(kT0, 1.0);
  for (int k = 0; k < 3; ++k) {
    ros2::CompressedImage garbage;
    garbage.header.stamp = ros2::Time::FromNs(kT0 + 1'000'000'000 + k * 10'000'000);
    garbage.format = "jpeg";
    garbage.data.assign(5000, 0x5a);
    bad_jpeg.Publish(garbage);
    ros2::Image wrong;
    wrong.header.stamp = garbage.header.stamp;
    wrong.width = 640, wrong.height = 480, wrong.encoding = "bgr8", wrong.step = 640;
    wrong.data.assign(640 * 480, 0);
    bad_raw.Publish(wrong);
    std::this_thread::sleep_for(10ms);
  }
  // 1.5 s with the wrist camera silent, then all three again for 1 s.
  const std::vector<bool> mute_close = {false, false, true};
  player.Play(kT0 + 1'050'000'000, 1.5, nullptr, &mute_close);
  const int64_t resumed_at = SteadyNs();
  player.Play(kT0 + 2'600'000'000, 1.0);
  WaitUntilAnswered(cell);
  listening = false;
  listener.join();
  stop = true;
  run.join();

  int64_t close_last_frame = 0;
  for (const PlayedFrame& f : part1) {
    if (f.camera == 2) close_last_frame = std::max(close_last_frame, f.steady_ns);
  }
  // The stop is reported on the status topic within a second of the camera's last frame,
  // and its return too.
  int64_t reported = 0, back = 0;
  for (size_t i = 0; i < statuses.size(); ++i) {
    const bool stopped = statuses[i]["cameras"][2]["stopped"].get<bool>();
    if (stopped && reported == 0 && status_at[i] > close_last_frame) reported = status_at[i];
    if (!stopped && reported != 0 && back == 0 && status_at[i] > resumed_at) back = status_at[i];
  }
  ASSERT_GT(reported, 0) << "the wrist camera's stop was never reported";
  EXPECT_LE(reported - close_last_frame, 1'000'000'000)
      << (reported - close_last_frame) / 1e6 << " ms";
  EXPECT_GT(back, 0) << "the wrist camera's return was never reported";
  std::printf("wrist camera stop reported %.0f ms after its last frame\n",
              (reported - close_last_frame) / 1e6);

  // The bad frames are counted, and sets before the stop and after the return were rewarded
  // (by their stamps: the first rewards wait for the plan).
  const json s = cell.Status();
  EXPECT_GE(s["cameras"][1]["undecodable"].get<int64_t>(), 1) << s.dump(2);
  EXPECT_GE(s["cameras"][0]["bad_layout"].get<int64_t>(), 1) << s.dump(2);
  size_t before = 0, after = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].status, 0) << got[i].message;
    const int64_t stamp = got[i].header.stamp.ToNs();
    if (stamp < kT0 + 1'000'000'000) ++before;
    if (stamp >= kT0 + 2'600'000'000) ++after;
  }
  EXPECT_GE(before, 10u) << s.dump(2);
  EXPECT_GE(after, 10u) << "no rewards once the wrist camera is back: " << s.dump(2);
}

TEST_F(CellTest, AnOperatorStartsAndStopsEpisodesWithTheInstructionFromATopic) {
  CellConfig config = Config("cell-c");
  config.text.clear();
  config.instruction_topic = "/tevir/instruction";
  config.episode.start = EpisodeStart::kOperator;
  Cell cell(config);
  std::atomic<bool> stop{false};
  std::thread run = Start(cell, stop);
  ros2::Subscription<ros2::TevirReward> rewards(*participant_, "/tevir/reward",
                                                ros2::Qos::kDefault);
  ros2::Publisher<ros2::String> instruction(*participant_, "/tevir/instruction",
                                            ros2::Qos::kDefault);
  ros2::Publisher<ros2::String> operator_commands(*participant_, "/tevir/episode",
                                                  ros2::Qos::kDefault);
  ASSERT_TRUE(rewards.WaitForPublishers(1, 10s));
  ASSERT_TRUE(instruction.WaitForSubscribers(1, 10s));
  ASSERT_TRUE(operator_commands.WaitForSubscribers(1, 10s));
  CameraPlayer player(*participant_, Cameras(), *episode_, kStepHz);
  ASSERT_TRUE(player.WaitForSubscribers(1, 10s));
  std::vector<ros2::TevirReward> got;
  std::atomic<bool> listening{true};
  std::thread listener([&] {
    while (listening) {
      if (rewards.Take(&got) == 0) std::this_thread::sleep_for(1ms);
    }
  });
  // Observations sent, once the synchroniser has let go of the last frames.
  auto sent = [&] {
    std::this_thread::sleep_for(200ms);
    return cell.Status()["sent"].get<int64_t>();
  };
  instruction.Publish(ros2::String{"Open a drawer."});
  player.Play(kT0, 0.6);
  EXPECT_EQ(sent(), 0) << "no episode before the operator's start";
  operator_commands.Publish(ros2::String{"start"});
  player.Play(kT0 + 700'000'000, 1.0);
  const int64_t during = sent();
  EXPECT_GE(during, 10);
  operator_commands.Publish(ros2::String{"stop"});
  std::this_thread::sleep_for(100ms);
  player.Play(kT0 + 1'800'000'000, 0.6);
  EXPECT_EQ(sent(), during) << "nothing sent after the operator's stop";
  WaitUntilAnswered(cell);
  listening = false;
  listener.join();
  stop = true;
  run.join();
  const json s = cell.Status();
  EXPECT_EQ(s["episodes"].get<int64_t>(), 1);
  EXPECT_EQ(s["text"].get<std::string>(), "Open a drawer.");
  EXPECT_EQ(s["rewards_ok"].get<int64_t>(), during) << s.dump(2);
  ASSERT_EQ(static_cast<int64_t>(got.size()), during);
  for (const auto& r : got) {
    EXPECT_EQ(r.status, 0) << r.message;
    EXPECT_EQ(r.episode, got.front().episode);
    EXPECT_GE(r.header.stamp.ToNs(), kT0 + 700'000'000) << "a set from before the start";
    EXPECT_LT(r.header.stamp.ToNs(), kT0 + 1'800'000'000) << "a set from after the stop";
  }
}

// The bytes rmw (and so rosbag2) stores: options 00 00 and no trailing pad (Serialize writes
// Cyclone's padded form).
std::vector<uint8_t> RmwBytes(std::vector<uint8_t> cdr) {
  const size_t pad = cdr[3] & 3u;
  cdr[2] = 0, cdr[3] = 0;
  cdr.resize(cdr.size() - pad);
  return cdr;
}

// Records the episode as a cell's `ros2 bag record` would: the three cameras at their rates,
// each frame received 3-5 ms after its stamp, best-effort QoS, rmw's bytes.
void WriteCellBag(const std::string& folder, const std::string& storage, const dds::Participant& p,
                  const std::vector<std::vector<RgbImage>>& episode) {
  bag::rosbag2::Rosbag2WriterOptions wo;
  wo.storage_identifier = storage;
  bag::rosbag2::Rosbag2Writer writer(folder, wo);
  const std::vector<PlayedCamera> cams = Cameras();
  bag::rosbag2::QosProfile sensor;
  sensor.reliability = bag::rosbag2::Reliability::kBestEffort;
  sensor.depth = 5;
  std::vector<size_t> topic;
  for (const PlayedCamera& c : cams) {
    const bool packed = IsCompressedEncoding(c.encoding);
    topic.push_back(writer.AddTopic(
        {c.topic,
         packed ? "sensor_msgs/msg/CompressedImage" : "sensor_msgs/msg/Image",
         "cdr",
         {sensor},
         ""},
        {"ros2msg", packed ? "std_msgs/Header header\nstring format\nuint8[] data\n"
                           : "std_msgs/Header header\nuint32 height\nuint32 width\nstring "
                             "encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n"}));
  }
  struct Event {
    int64_t received;
    size_t camera;
    std::vector<uint8_t> cdr;
  };
  std::vector<Event> events;
  for (size_t c = 0; c < cams.size(); ++c) {
    for (int k = 0; k / cams[c].rate_hz < (kSteps - 0.5) / kStepHz; ++k) {
      const double t = k / cams[c].rate_hz;
      const int step = static_cast<int>(std::lround(t * kStepHz));
      const ros2::Header header{
          ros2::Time::FromNs(kT0 + static_cast<int64_t>(std::llround(t * 1e9))),
          "camera_" + std::to_string(c)};
      const RgbImage& view = episode[static_cast<size_t>(step)][static_cast<size_t>(cams[c].view)];
      std::vector<uint8_t> cdr;
      if (IsCompressedEncoding(cams[c].encoding)) {
        ros2::CompressedImage m = CompressedFrame(view, cams[c]);
        m.header = header;
        cdr = ros2::Serialize(p, m);
      } else {
        ros2::Image m = RawFrame(view, cams[c]);
        m.header = header;
        cdr = ros2::Serialize(p, m);
      }
      events.push_back({header.stamp.ToNs() + 3'000'000 + static_cast<int64_t>(c) * 1'000'000, c,
                        RmwBytes(std::move(cdr))});
    }
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.received < b.received; });
  for (const Event& e : events) writer.Write(topic[e.camera], e.received, e.cdr);
  writer.Close();
}

TEST_F(CellTest, RelabelsRosbag2SqliteAndMcapRecordingsOfTheCell) {
  const fs::path dir = *dir_ / "relabel";
  fs::create_directories(dir);
  const std::string cell_yaml = (dir / "cell.yaml").string();
  std::ofstream(cell_yaml) << "task: drawer-open\nplan_seed: 42\nviews:\n"
                              "  left: /cam_left/image_raw\n"
                              "  top: /cam_top/image_raw/compressed\n"
                              "  close: /wrist/image_raw\n";
  WriteCellBag((dir / "cell_sqlite").string(), "sqlite3", *participant_, *episode_);
  WriteCellBag((dir / "cell_mcap").string(), "mcap", *participant_, *episode_);

  // sqlite3, in-process, connected to the suite's server.
  bag::CellRelabelOptions o;
  o.in = (dir / "cell_sqlite").string();
  o.out = (dir / "out_sqlite").string();
  o.cell = cell_yaml;
  o.text = "Open a drawer.";
  o.connect = true;
  o.dds = *dds_;
  o.bag_storage = "sqlite3";
  const bag::CellRelabelSummary s = bag::RelabelCell(o);
  EXPECT_GE(s.sets, kSteps - 1);
  EXPECT_EQ(s.rewards_ok, s.sets);
  EXPECT_EQ(s.episodes, 1);
  const json sq = json::parse(std::ifstream(o.out + "/rewards.json"));
  ASSERT_EQ(sq["episodes"].size(), 1u);
  const json& steps = sq["episodes"][0]["steps"];
  ASSERT_EQ(static_cast<int64_t>(steps.size()), s.sets);

  // The same steps as tevir Observations of the original views.
  clients::RewardClient client(*participant_, "reference-relabel");
  client.WaitForServer(10s);
  clients::EpisodeSpec spec{"drawer-open", "Open a drawer.", {}};
  spec.overrides.seed = kPlanSeed;
  const uint64_t ep = client.StartEpisode(spec);
  for (size_t i = 0; i < steps.size(); ++i) {
    const int shown =
        static_cast<int>(std::lround((steps[i]["stamp_ns"].get<int64_t>() - kT0) / 1e9 * kStepHz));
    EXPECT_EQ(shown, static_cast<int>(i));
    const msg::Reward r = client.Score(
        MakeObservation("reference-relabel", ep, static_cast<uint32_t>(i), {"left", "top", "close"},
                        (*episode_)[static_cast<size_t>(shown)]),
        30s);
    EXPECT_NEAR(steps[i]["dist"].get<double>(), r.dist, 0.05) << "step " << i;
    if (steps[i]["m"].get<uint32_t>() == r.m) {
      EXPECT_NEAR(steps[i]["total"].get<double>(), r.total, 0.05) << "step " << i;
    }
  }
  client.EndEpisode(ep);

  // The new bag: the recording plus /tevir/reward, one per set, as tevir_msgs/Reward.
  {
    bag::rosbag2::Rosbag2Reader out(o.out + "/bag");
    bag::rosbag2::Rosbag2Reader in(o.in);
    EXPECT_EQ(out.message_count(), in.message_count() + static_cast<uint64_t>(s.sets));
    const int t = out.TopicIndex("/tevir/reward");
    ASSERT_GE(t, 0);
    EXPECT_EQ(out.topics()[static_cast<size_t>(t)].metadata.type, "tevir_msgs/msg/Reward");
    size_t k = 0;
    out.ForEach({"/tevir/reward"}, [&](size_t, int64_t, const std::vector<uint8_t>& cdr) {
      const ros2::TevirReward r = ros2::Deserialize<ros2::TevirReward>(*participant_, cdr);
      EXPECT_EQ(r.step, k);
      EXPECT_EQ(r.total, steps[k]["total"].get<double>());
      EXPECT_EQ(r.header.stamp.ToNs(), steps[k]["stamp_ns"].get<int64_t>());
      ++k;
      return true;
    });
    EXPECT_EQ(static_cast<int64_t>(k), s.sets);
  }

  // MCAP, through the command line: the same sets, the same rewards.
  const std::string out_mcap = (dir / "out_mcap").string();
  const std::string cmd = std::string(TEVIR_BAG_BIN) + " relabel --cell " + cell_yaml +
                          " --text 'Open a drawer.' " + (dir / "cell_mcap").string() + " --out " +
                          out_mcap + " --connect --domain " + std::to_string(dds_->domain_id) +
                          " --tag " + dds_->tag + " --bag mcap > " + (dir / "mcap.log").string() +
                          " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const json mc = json::parse(std::ifstream(out_mcap + "/rewards.json"));
  ASSERT_EQ(mc["episodes"][0]["steps"].size(), steps.size());
  for (size_t i = 0; i < steps.size(); ++i) {
    EXPECT_NEAR(mc["episodes"][0]["steps"][i]["total"].get<double>(),
                steps[i]["total"].get<double>(), 1e-9);
  }
  bag::rosbag2::Rosbag2Reader mcap_out(out_mcap + "/bag");
  EXPECT_EQ(mcap_out.storage_identifier(), "mcap");
  EXPECT_GE(mcap_out.TopicIndex("/tevir/reward"), 0);
}

TEST_F(CellTest, ATevirTaskFromAnOrchestratorStartsEachEpisode) {
  CellConfig config = Config("cell-d");
  config.text.clear();
  config.episode.start = EpisodeStart::kTevirTask;
  Cell cell(config);
  std::atomic<bool> stop{false};
  std::thread run = Start(cell, stop);
  ros2::Subscription<ros2::TevirReward> rewards(*participant_, "/tevir/reward",
                                                ros2::Qos::kDefault);
  dds::Writer<msg::Task> tasks(*participant_, dds::kTaskTopic, dds::QosProfile::kTask);
  ASSERT_TRUE(rewards.WaitForPublishers(1, 10s));
  ASSERT_TRUE(tasks.WaitForReaders(2, 10s));  // the cell's and the server's
  CameraPlayer player(*participant_, Cameras(), *episode_, kStepHz);
  ASSERT_TRUE(player.WaitForSubscribers(1, 10s));
  std::vector<ros2::TevirReward> got;
  std::atomic<bool> listening{true};
  std::thread listener([&] {
    while (listening) {
      if (rewards.Take(&got) == 0) std::this_thread::sleep_for(1ms);
    }
  });
  auto settle = [&] {
    std::this_thread::sleep_for(300ms);
    return cell.Status()["sent"].get<int64_t>();
  };
  player.Play(kT0, 0.5);
  EXPECT_EQ(settle(), 0) << "no episode before a Task";
  tasks.Write(msg::Task{"cell-d", 77, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
  std::this_thread::sleep_for(200ms);
  player.Play(kT0 + 600'000'000, 1.0);
  const int64_t first = settle();
  EXPECT_GE(first, 10);
  tasks.Write(msg::Task{"cell-d", 78, "drawer-open", "Open a drawer.", {}, msg::NowNs()});
  std::this_thread::sleep_for(200ms);
  player.Play(kT0 + 1'700'000'000, 1.0);
  EXPECT_GE(settle(), first + 10);
  WaitUntilAnswered(cell);
  listening = false;
  listener.join();
  stop = true;
  run.join();
  std::map<uint64_t, int> by_episode;
  for (const auto& r : got) {
    EXPECT_EQ(r.status, 0) << r.message;
    ++by_episode[r.episode];
  }
  EXPECT_EQ(by_episode.size(), 2u);
  EXPECT_GE(by_episode[77], 10);
  EXPECT_GE(by_episode[78], 10);
  EXPECT_EQ(cell.Status()["episodes"].get<int64_t>(), 2);
}

}  // namespace
}  // namespace tevir::cell
