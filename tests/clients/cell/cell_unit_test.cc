// The cell's DDS-free parts: ApproximateTime synchronisation, frame conversion and resizing,
// the cell config, and the frame assembler's accounting of bad frames.

#include <algorithm>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "base/check.h"
#include "clients/cell/approximate_sync.h"
#include "clients/cell/camera_player.h"
#include "clients/cell/cell_config.h"
#include "clients/cell/frame_assembler.h"
#include "clients/cell/frame_convert.h"
#include "clients/synthetic_scene.h"

namespace tevir::cell {
namespace {

constexpr int64_t kMs = 1'000'000;

struct Msg {
  int topic = 0;
  int64_t stamp = 0;
};
using Set = std::vector<int64_t>;  // stamps, by topic

// Feeds `arrivals` (topic, stamp) in order; returns the sets and the dropped stamps.
std::vector<Set> Sync(int topics, const SyncParams& params,
                      const std::vector<std::pair<int, int64_t>>& arrivals,
                      std::vector<std::pair<int, int64_t>>* dropped = nullptr) {
  std::vector<Set> sets;
  ApproximateSync<Msg> sync(
      topics, params, [](const Msg& m) { return m.stamp; },
      [&](std::vector<Msg>&& s) {
        Set out;
        for (const Msg& m : s) out.push_back(m.stamp);
        sets.push_back(out);
      },
      [&](int t, Msg&& m) {
        if (dropped) dropped->push_back({t, m.stamp});
      });
  for (const auto& [t, s] : arrivals) sync.Add(t, Msg{t, s});
  return sets;
}

// Camera stamps at `hz` from `phase` ms for `seconds`.
std::vector<int64_t> Stamps(double hz, double phase_ms, double seconds) {
  std::vector<int64_t> out;
  for (int k = 0; phase_ms * kMs + k * 1e9 / hz < seconds * 1e9; ++k) {
    out.push_back(static_cast<int64_t>(phase_ms * kMs + k * 1e9 / hz));
  }
  return out;
}

// All topics' stamps merged by arrival = stamp + a per-message delay (order within a topic kept).
std::vector<std::pair<int, int64_t>> Merge(const std::vector<std::vector<int64_t>>& topics,
                                           uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int64_t> delay(0, 40 * kMs);
  std::vector<std::tuple<int64_t, int, int64_t>> events;  // arrival, topic, stamp
  for (size_t t = 0; t < topics.size(); ++t) {
    int64_t last = 0;
    for (int64_t s : topics[t]) {
      last = std::max(last, s + (seed == 0 ? 0 : delay(rng)));
      events.emplace_back(last, static_cast<int>(t), s);
    }
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
  std::vector<std::pair<int, int64_t>> out;
  for (const auto& [a, t, s] : events) out.push_back({t, s});
  return out;
}

TEST(ApproximateSyncTest, EqualStampsMakeOneSetEach) {
  const std::vector<int64_t> s = Stamps(30, 0, 1.0);
  const std::vector<Set> sets = Sync(3, SyncParams{}, Merge({s, s, s}, 0));
  // Every stamp but the last forms a set (the last is emitted once a later frame proves it).
  ASSERT_GE(sets.size(), s.size() - 1);
  for (size_t i = 0; i < sets.size(); ++i) EXPECT_EQ(sets[i], (Set{s[i], s[i], s[i]}));
}

TEST(ApproximateSyncTest, ThreeRatesGiveTightOrderedSetsWhateverTheArrivalOrder) {
  const std::vector<std::vector<int64_t>> topics = {Stamps(30, 0, 2.0), Stamps(25, 3, 2.0),
                                                    Stamps(15, 1, 2.0)};
  const std::vector<Set> reference = Sync(3, SyncParams{}, Merge(topics, 0));
  // One set per frame of the slowest camera (less the last, which nothing proves yet).
  EXPECT_GE(reference.size(), topics[2].size() - 2);
  EXPECT_LE(reference.size(), topics[2].size());
  for (size_t i = 0; i < reference.size(); ++i) {
    const Set& set = reference[i];
    const int64_t spread =
        *std::max_element(set.begin(), set.end()) - *std::min_element(set.begin(), set.end());
    // The 25 Hz camera is at most half its period (20 ms) from any 15 Hz frame, the 30 Hz one at
    // most 16.7 ms: the best set spreads no more than 20 ms.
    EXPECT_LE(spread, 20 * kMs) << "set " << i;
    if (i > 0) {
      for (int t = 0; t < 3; ++t) EXPECT_GT(set[t], reference[i - 1][t]) << "sets cross";
    }
  }
  // The output depends on the stamps alone, not on how the topics interleave in arrival.
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    EXPECT_EQ(Sync(3, SyncParams{}, Merge(topics, seed)), reference) << "seed " << seed;
  }
}

TEST(ApproximateSyncTest, PicksTheTightestSetAndDropsTheRest) {
  // A at 0, 10, 20, 30; B at 2, 19, 40. Best sets: (0, 2), (20, 19); A's 10 is dropped.
  std::vector<std::pair<int, int64_t>> dropped;
  const std::vector<Set> sets = Sync(2, SyncParams{},
                                     {{0, 0},
                                      {1, 2 * kMs},
                                      {0, 10 * kMs},
                                      {0, 20 * kMs},
                                      {1, 19 * kMs},
                                      {0, 30 * kMs},
                                      {1, 40 * kMs},
                                      {0, 45 * kMs}},
                                     &dropped);
  ASSERT_GE(sets.size(), 2u);
  EXPECT_EQ(sets[0], (Set{0, 2 * kMs}));
  EXPECT_EQ(sets[1], (Set{20 * kMs, 19 * kMs}));
  EXPECT_NE(std::find(dropped.begin(), dropped.end(), std::make_pair(0, 10 * kMs)), dropped.end());
}

TEST(ApproximateSyncTest, MaxIntervalRefusesWideSets) {
  SyncParams p;
  p.max_interval_ns = 5 * kMs;
  // B lags A by 8 ms: no set is tight enough.
  EXPECT_TRUE(Sync(2, p, Merge({Stamps(30, 0, 1.0), Stamps(30, 8, 1.0)}, 0)).empty());
  p.max_interval_ns = 10 * kMs;
  EXPECT_FALSE(Sync(2, p, Merge({Stamps(30, 0, 1.0), Stamps(30, 8, 1.0)}, 0)).empty());
}

TEST(ApproximateSyncTest, QueueOverflowDropsTheOldest) {
  SyncParams p;
  p.queue_size = 3;
  std::vector<std::pair<int, int64_t>> dropped;
  // Topic 1 is silent: topic 0 keeps only its 3 newest.
  std::vector<std::pair<int, int64_t>> in;
  for (int k = 0; k < 6; ++k) in.push_back({0, k * 10 * kMs});
  in.push_back({1, 50 * kMs});
  in.push_back({0, 60 * kMs});
  in.push_back({1, 61 * kMs});
  const std::vector<Set> sets = Sync(2, p, in, &dropped);
  ASSERT_GE(sets.size(), 1u);
  EXPECT_EQ(sets[0], (Set{50 * kMs, 50 * kMs}));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NE(std::find(dropped.begin(), dropped.end(), std::make_pair(0, k * 10 * kMs)),
              dropped.end());
  }
}

TEST(ApproximateSyncTest, KnownGapsEmitASetWithoutWaitingForTheNextFrame) {
  // Two cameras 10 ms apart: without gaps the set waits for camera 0's next frame (it might
  // come at 10 ms and make a tighter set); knowing camera 0 is at least 30 ms apart, the set is
  // emitted as soon as both frames are in.
  const std::vector<std::pair<int, int64_t>> two = {{0, 0}, {1, 10 * kMs}};
  EXPECT_TRUE(Sync(2, SyncParams{}, two).empty());
  SyncParams p;
  p.min_gap_ns = {30 * kMs, 30 * kMs};
  EXPECT_EQ(Sync(2, p, two), (std::vector<Set>{{0, 10 * kMs}}));
}

ros2::Image RawImage(const RgbImage& rgb, const std::string& encoding, uint32_t pad = 0) {
  ros2::Image m;
  m.width = static_cast<uint32_t>(rgb.width);
  m.height = static_cast<uint32_t>(rgb.height);
  m.encoding = encoding;
  const int ch = encoding == "mono8" ? 1 : (encoding == "rgba8" || encoding == "bgra8") ? 4 : 3;
  m.step = m.width * ch + pad;
  m.data.assign(static_cast<size_t>(m.step) * m.height, 0xee);
  for (int y = 0; y < rgb.height; ++y) {
    for (int x = 0; x < rgb.width; ++x) {
      const uint8_t* p = &rgb.pixels[(static_cast<size_t>(y) * rgb.width + x) * 3];
      uint8_t* q = &m.data[y * m.step + x * ch];
      if (encoding == "rgb8") q[0] = p[0], q[1] = p[1], q[2] = p[2];
      if (encoding == "bgr8") q[0] = p[2], q[1] = p[1], q[2] = p[0];
      if (encoding == "rgba8") q[0] = p[0], q[1] = p[1], q[2] = p[2], q[3] = 7;
      if (encoding == "bgra8") q[0] = p[2], q[1] = p[1], q[2] = p[0], q[3] = 7;
      if (encoding == "mono8") q[0] = p[1];
    }
  }
  return m;
}

RgbImage TestImage() { return SyntheticScene(3).Render(SyntheticScene(3).ExpertState(0.5))[0]; }

double MeanAbsDiff(const RgbImage& a, const RgbImage& b) {
  EXPECT_EQ(a.pixels.size(), b.pixels.size());
  double s = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) s += std::abs(a.pixels[i] - b.pixels[i]);
  return s / a.pixels.size();
}

TEST(FrameConvertTest, EveryRawEncodingWithRowPadding) {
  const RgbImage img = TestImage();
  for (const char* e : {"rgb8", "bgr8", "rgba8", "bgra8"}) {
    EXPECT_EQ(ImageToRgb(RawImage(img, e)).pixels, img.pixels) << e;
    EXPECT_EQ(ImageToRgb(RawImage(img, e, 5)).pixels, img.pixels) << e << " with row padding";
  }
  const RgbImage mono = ImageToRgb(RawImage(img, "mono8"));
  for (size_t i = 0; i < mono.pixels.size(); i += 3) {
    EXPECT_EQ(mono.pixels[i], img.pixels[i + 1]);
    EXPECT_EQ(mono.pixels[i + 2], img.pixels[i + 1]);
  }
}

TEST(FrameConvertTest, BadFramesNameTheirProblem) {
  const RgbImage img = TestImage();
  auto problem = [](const ros2::Image& m) {
    try {
      ImageToRgb(m);
    } catch (const FrameError& e) {
      return std::string(ToString(e.problem()));
    }
    return std::string("none");
  };
  ros2::Image m = RawImage(img, "bgr8");
  m.step -= 1;  // a wrong step
  EXPECT_EQ(problem(m), "layout");
  m = RawImage(img, "bgr8");
  m.data.pop_back();
  EXPECT_EQ(problem(m), "layout");
  m = RawImage(img, "bgr8");
  m.encoding = "16UC1";
  EXPECT_EQ(problem(m), "encoding");
  m.encoding = "rgb8";
  m.width = 0;
  EXPECT_EQ(problem(m), "layout");
  ros2::CompressedImage c;
  c.format = "jpeg";
  c.data = {0xff, 0xd8, 0xff, 0x00, 0x12};  // a JPEG start, then garbage
  try {
    CompressedToRgb(c);
    ADD_FAILURE() << "garbage decoded";
  } catch (const FrameError& e) {
    EXPECT_EQ(e.problem(), FrameProblem::kUndecodable);
  }
}

// Found by fuzz_image_view: bytes with "DICM" at offset 128 sent OpenCV's imdecode into its
// DICOM reader, which crashed. Only PNG and JPEG with a header reach the decoder now.
TEST(FrameConvertTest, OtherFormatsNeverReachTheDecoder) {
  ros2::CompressedImage dicom;
  dicom.format = "jpeg";
  dicom.data.assign(200, 0xf2);
  dicom.data[128] = 'D', dicom.data[129] = 'I', dicom.data[130] = 'C', dicom.data[131] = 'M';
  try {
    CompressedToRgb(dicom);
    ADD_FAILURE() << "decoded";
  } catch (const FrameError& e) {
    EXPECT_EQ(e.problem(), FrameProblem::kUndecodable);
  }
  EXPECT_THROW(DecodeCompressed(dicom.data), InvalidArgument);
}

TEST(FrameConvertTest, JpegAndPngDecode) {
  const RgbImage img = TestImage();
  cv::Mat bgr(img.height, img.width, CV_8UC3);
  for (size_t i = 0; i < img.pixels.size(); i += 3) {
    bgr.data[i] = img.pixels[i + 2], bgr.data[i + 1] = img.pixels[i + 1],
    bgr.data[i + 2] = img.pixels[i];
  }
  ros2::CompressedImage png;
  png.format = "png";
  cv::imencode(".png", bgr, png.data);
  EXPECT_EQ(CompressedToRgb(png).pixels, img.pixels);
  ros2::CompressedImage jpeg;
  jpeg.format = "bgr8; jpeg compressed bgr8";
  cv::imencode(".jpg", bgr, jpeg.data, {cv::IMWRITE_JPEG_QUALITY, 90});
  EXPECT_LT(MeanAbsDiff(CompressedToRgb(jpeg), img), 6.0);
}

TEST(FrameConvertTest, ReducedJpegDecodeKeepsTheModelsResolution) {
  EXPECT_EQ(MaxReduction(640, 480, 64, 64, ResizePolicy::kCenterCrop), 4);  // 480 / 4 = 120
  EXPECT_EQ(MaxReduction(320, 240, 64, 64, ResizePolicy::kCenterCrop), 2);
  EXPECT_EQ(MaxReduction(64, 64, 64, 64, ResizePolicy::kCenterCrop), 1);
  EXPECT_EQ(MaxReduction(1280, 720, 64, 64, ResizePolicy::kStretch), 8);
  EXPECT_EQ(MaxReduction(640, 480, 64, 64, ResizePolicy::kLetterbox), 8);  // inner 64 x 48: 80 x 60
  const RgbImage view = TestImage();
  const RgbImage frame = EmbedView(view, 640, 480);
  cv::Mat bgr(frame.height, frame.width, CV_8UC3);
  for (size_t i = 0; i < frame.pixels.size(); i += 3) {
    bgr.data[i] = frame.pixels[i + 2], bgr.data[i + 1] = frame.pixels[i + 1],
    bgr.data[i + 2] = frame.pixels[i];
  }
  ros2::CompressedImage jpeg;
  cv::imencode(".jpg", bgr, jpeg.data, {cv::IMWRITE_JPEG_QUALITY, 90});
  ASSERT_TRUE(CompressedImageSize(jpeg.data).has_value());
  EXPECT_EQ(CompressedImageSize(jpeg.data)->width, 640);
  EXPECT_EQ(CompressedImageSize(jpeg.data)->height, 480);
  const RgbImage full = CompressedToRgb(jpeg, 1);
  const RgbImage quarter = CompressedToRgb(jpeg, 4);
  EXPECT_EQ(quarter.width, 160);
  const RgbImage a = FitImage(full, 64, 64, ResizePolicy::kCenterCrop, Interpolation::kArea);
  const RgbImage b = FitImage(quarter, 64, 64, ResizePolicy::kCenterCrop, Interpolation::kArea);
  EXPECT_LT(MeanAbsDiff(a, view), 4.0);
  EXPECT_LT(MeanAbsDiff(b, view), 4.0);
}

TEST(FrameConvertTest, CentreCropUndoesTheCameraEmbedding) {
  const RgbImage view = TestImage();
  for (auto [w, h] : {std::pair{640, 480}, std::pair{320, 240}, std::pair{480, 640}}) {
    const RgbImage frame = EmbedView(view, w, h);
    const RgbImage back = FitImage(frame, 64, 64, ResizePolicy::kCenterCrop, Interpolation::kArea);
    ASSERT_EQ(back.width, 64);
    EXPECT_LT(MeanAbsDiff(back, view), 4.0) << w << "x" << h;
    // Letterbox keeps the bars: the result differs more.
    EXPECT_GT(
        MeanAbsDiff(FitImage(frame, 64, 64, ResizePolicy::kLetterbox, Interpolation::kArea), view),
        MeanAbsDiff(back, view));
  }
  const RgbImage lb =
      FitImage(EmbedView(view, 640, 480), 64, 32, ResizePolicy::kLetterbox, Interpolation::kLinear);
  EXPECT_EQ(lb.width, 64);
  EXPECT_EQ(lb.height, 32);
}

TEST(CellConfigTest, ParsesAndDefaults) {
  const CellConfig c = ParseCellConfig(R"(
source: cell-a
task: drawer-open
text: "Open a drawer."
views:
  left: /cam_left/image_raw
  close: {topic: /wrist/image_raw/compressed, min_gap_s: 0.03}
sync: {queue_size: 5, max_interval_s: 0.05}
image: {resize: letterbox, interpolation: linear}
episode: {start: operator, timeout_s: 30}
ros: {domain_id: 3}
)");
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].view, "left");
  EXPECT_FALSE(c.cameras[0].compressed);
  EXPECT_EQ(c.cameras[1].view, "close");
  EXPECT_TRUE(c.cameras[1].compressed);
  EXPECT_EQ(c.sync.min_gap_ns, (std::vector<int64_t>{0, 30 * kMs}));
  EXPECT_EQ(c.sync.max_interval_ns, 50 * kMs);
  EXPECT_EQ(c.sync.queue_size, 5);
  EXPECT_EQ(c.resize, ResizePolicy::kLetterbox);
  EXPECT_EQ(c.interpolation, Interpolation::kLinear);
  EXPECT_EQ(c.episode.start, EpisodeStart::kOperator);
  EXPECT_EQ(c.ros_dds.domain_id, 3u);
  EXPECT_EQ(c.reward_topic, "/tevir/reward");
  EXPECT_EQ(c.camera_qos, ros2::Qos::kSensorData);
}

TEST(CellConfigTest, TheExampleParses) {
  const CellConfig c = LoadCellConfig(TEVIR_SOURCE_DIR "/clients/cell/config/example.yaml");
  ASSERT_EQ(c.cameras.size(), 3u);
  EXPECT_TRUE(c.cameras[1].compressed);
  EXPECT_EQ(c.episode.start, EpisodeStart::kOperator);
}

TEST(CellConfigTest, ErrorsNameTheKey) {
  auto error = [](const std::string& yaml) {
    try {
      ParseCellConfig(yaml);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string ok = "task: t\ntext: x\nviews: {left: /a}\n";
  EXPECT_EQ(error(ok), "no error");
  EXPECT_NE(error(ok + "colour: red\n").find("colour"), std::string::npos);
  EXPECT_NE(error("text: x\nviews: {left: /a}\n").find("task"), std::string::npos);
  EXPECT_NE(error("task: t\nviews: {left: /a}\n").find("text"), std::string::npos);
  EXPECT_NE(error("task: t\ntext: x\nviews: {left: a}\n").find("absolute"), std::string::npos);
  EXPECT_NE(error(ok + "image: {resize: squash}\n").find("center_crop"), std::string::npos);
  EXPECT_NE(error("task: t\ntext: x\nviews: {left: /a, top: /a}\n").find("same topic"),
            std::string::npos);
}

TEST(FrameAssemblerTest, BadFramesAreCountedAndNeverStopTheSets) {
  CellConfig c = ParseCellConfig(
      "task: t\ntext: x\n"
      "views: {left: {topic: /a, min_gap_s: 0.03}, top: {topic: /b/compressed, min_gap_s: "
      "0.03}}\n");
  std::vector<FrameSet> sets;
  FrameAssembler a(c, [&](FrameSet&& s) { sets.push_back(std::move(s)); });
  const RgbImage img = EmbedView(TestImage(), 320, 240);
  ros2::CompressedImage good;
  {
    cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.pixels.data()));
    cv::imencode(".png", rgb, good.data);
  }
  std::string error;
  for (int k = 0; k < 10; ++k) {
    const ros2::Time t = ros2::Time::FromNs(k * 33 * kMs);
    ros2::Image raw = RawImage(img, "rgb8");
    raw.header.stamp = t;
    if (k == 3) raw.step += 1;  // wrong step
    ros2::CompressedImage packed = good;
    packed.header.stamp = t;
    if (k == 5) packed.data.resize(20);  // a truncated image
    const bool raw_ok = a.Add(0, raw, k, &error);
    EXPECT_EQ(raw_ok, k != 3) << error;
    const bool packed_ok = a.Add(1, packed, k, &error);
    EXPECT_EQ(packed_ok, k != 5) << error;
  }
  ros2::Image old = RawImage(img, "rgb8");
  old.header.stamp = ros2::Time::FromNs(0);
  EXPECT_FALSE(a.Add(0, old, 11, &error));
  EXPECT_NE(error.find("older"), std::string::npos);
  EXPECT_EQ(a.counts()[0].bad_layout, 1);
  EXPECT_EQ(a.counts()[0].out_of_order, 1);
  EXPECT_EQ(a.counts()[1].undecodable, 1);
  EXPECT_EQ(a.counts()[0].received, 11);
  // Frames 3 and 5 lost a partner: 8 sets, each at the model's size, stamped by its frames.
  ASSERT_EQ(sets.size(), 8u);
  for (const FrameSet& s : sets) {
    ASSERT_EQ(s.views.size(), 2u);
    EXPECT_EQ(s.views[0].width, 64);
    EXPECT_EQ(s.views[1].height, 64);
    EXPECT_EQ(s.spread_ns, 0);
  }
  EXPECT_EQ(a.counts()[0].used, 8);
  EXPECT_EQ(a.counts()[1].dropped + a.counts()[0].dropped, 2);
}

}  // namespace
}  // namespace tevir::cell
