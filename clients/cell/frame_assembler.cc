#include "clients/cell/frame_assembler.h"

#include <algorithm>

#include "base/check.h"

namespace tevir::cell {

FrameAssembler::FrameAssembler(const CellConfig& config, std::function<void(FrameSet&&)> on_set)
    : config_(config), on_set_(std::move(on_set)), counts_(config.cameras.size()) {
  TEVIR_THROW_UNLESS(!config_.cameras.empty(), "a cell needs at least one camera");
  MakeSync();
}

FrameAssembler::~FrameAssembler() = default;

void FrameAssembler::MakeSync() {
  SyncParams params = config_.sync;
  params.min_gap_ns.resize(config_.cameras.size(), 0);
  sync_ = std::make_unique<ApproximateSync<Frame>>(
      static_cast<int>(config_.cameras.size()), params, [](const Frame& f) { return f.stamp_ns; },
      [this](std::vector<Frame>&& frames) {
        FrameSet set;
        int64_t oldest = frames.front().stamp_ns, newest = oldest;
        for (size_t i = 0; i < frames.size(); ++i) {
          oldest = std::min(oldest, frames[i].stamp_ns);
          newest = std::max(newest, frames[i].stamp_ns);
          set.completed_ns = std::max(set.completed_ns, frames[i].received_ns);
          set.views.push_back(std::move(frames[i].image));
          ++counts_[i].used;
        }
        set.header.stamp = ros2::Time::FromNs(newest);
        set.header.frame_id = config_.frame_id;
        set.spread_ns = newest - oldest;
        ++sets_;
        on_set_(std::move(set));
      },
      [this](int topic, Frame&&) { ++counts_[static_cast<size_t>(topic)].dropped; });
}

template <typename M, typename Decode>
bool FrameAssembler::AddDecoded(int camera, const M& message, int64_t received_ns,
                                std::string* error, const Decode& decode) {
  TEVIR_THROW_UNLESS(camera >= 0 && static_cast<size_t>(camera) < counts_.size(), "camera ", camera,
                     " out of range");
  CameraCounts& c = counts_[static_cast<size_t>(camera)];
  ++c.received;
  const int64_t stamp = message.header.stamp.ToNs();
  if (c.received > 1 && stamp < c.last_stamp_ns) {
    ++c.out_of_order;
    if (error) {
      *error = internal::Concat("stamp ", stamp, " ns is older than the previous frame's (",
                                c.last_stamp_ns, " ns)");
    }
    return false;
  }
  Frame frame;
  try {
    frame.image = FitImage(decode(message), config_.width, config_.height, config_.resize,
                           config_.interpolation);
  } catch (const FrameError& e) {
    switch (e.problem()) {
      case FrameProblem::kEncoding:
        ++c.bad_encoding;
        break;
      case FrameProblem::kLayout:
        ++c.bad_layout;
        break;
      case FrameProblem::kUndecodable:
        ++c.undecodable;
        break;
    }
    if (error) *error = std::string(ToString(e.problem())) + ": " + e.what();
    return false;
  } catch (const std::exception& e) {  // OpenCV or a check: the frame is refused, never the cell
    ++c.undecodable;
    if (error) *error = std::string("undecodable: ") + e.what();
    return false;
  }
  c.last_stamp_ns = stamp;
  frame.stamp_ns = stamp;
  frame.received_ns = received_ns;
  sync_->Add(camera, std::move(frame));
  return true;
}

bool FrameAssembler::Add(int camera, const ros2::Image& image, int64_t received_ns,
                         std::string* error) {
  return AddDecoded(camera, image, received_ns, error, &ImageToRgb);
}

bool FrameAssembler::Add(int camera, const ros2::CompressedImage& image, int64_t received_ns,
                         std::string* error) {
  return AddDecoded(camera, image, received_ns, error, [this](const ros2::CompressedImage& m) {
    const bool jpeg = m.data.size() >= 2 && m.data[0] == 0xff && m.data[1] == 0xd8;
    return CompressedToRgb(m, [this, jpeg](const ImageSize& size) {
      if (!config_.jpeg_reduced_decode || !jpeg) return 1;
      return MaxReduction(size.width, size.height, config_.width, config_.height, config_.resize);
    });
  });
}

void FrameAssembler::Reset() {
  for (size_t i = 0; i < counts_.size(); ++i) {
    counts_[i].dropped += static_cast<int64_t>(sync_->pending(static_cast<int>(i)));
  }
  MakeSync();
}

}  // namespace tevir::cell
