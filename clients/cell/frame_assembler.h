#pragma once

// The DDS-free core of a robot cell: camera frames in (any encoding, size, rate), synchronised
// sets of model-size views out. The live adapter (cell.h) and `tevir-bag relabel --cell` feed
// it the same way, so a recorded cell episode gives the sets the live cell gave.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "clients/cell/approximate_sync.h"
#include "clients/cell/cell_config.h"
#include "clients/cell/frame_convert.h"
#include "idl/ros2/ros2_messages.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::cell {

/// What a camera has delivered.
struct CameraCounts {
  int64_t received = 0;
  int64_t used = 0;          ///< in a synchronised set
  int64_t dropped = 0;       ///< decoded, but left out by the synchroniser
  int64_t bad_encoding = 0;  ///< FrameProblem::kEncoding
  int64_t bad_layout = 0;    ///< FrameProblem::kLayout (e.g. a wrong step)
  int64_t undecodable = 0;   ///< FrameProblem::kUndecodable
  int64_t out_of_order = 0;  ///< stamp older than the camera's previous frame: refused
  int64_t last_stamp_ns = 0;
  int64_t bad() const { return bad_encoding + bad_layout + undecodable + out_of_order; }
};

/// One synchronised set: a view per camera, at the model's size.
struct FrameSet {
  ros2::Header header;          ///< the newest frame's stamp; the cell's frame_id
  int64_t spread_ns = 0;        ///< newest minus oldest stamp
  int64_t completed_ns = 0;     ///< when the newest-arriving of its frames arrived (caller's clock)
  std::vector<RgbImage> views;  ///< in the config's camera order
};

/// Decodes, checks and synchronises camera frames. Not thread-safe.
class FrameAssembler {
 public:
  FrameAssembler(const CellConfig& config, std::function<void(FrameSet&&)> on_set);
  ~FrameAssembler();
  FrameAssembler(const FrameAssembler&) = delete;
  FrameAssembler& operator=(const FrameAssembler&) = delete;

  /// Adds a frame of `camera` (an index into config.cameras) that arrived at `received_ns`.
  /// Returns false, with the reason in `*error`, for a frame that cannot be used (counted).
  bool Add(int camera, const ros2::Image& image, int64_t received_ns, std::string* error);
  bool Add(int camera, const ros2::CompressedImage& image, int64_t received_ns, std::string* error);

  /// Drops every waiting frame (e.g. when an episode ends), counting them as dropped.
  void Reset();

  const std::vector<CameraCounts>& counts() const { return counts_; }
  int64_t sets() const { return sets_; }

 private:
  struct Frame {
    int64_t stamp_ns = 0;
    int64_t received_ns = 0;
    RgbImage image;
  };
  template <typename M, typename Decode>
  bool AddDecoded(int camera, const M& message, int64_t received_ns, std::string* error,
                  const Decode& decode);
  void MakeSync();

  const CellConfig config_;
  std::function<void(FrameSet&&)> on_set_;
  std::unique_ptr<ApproximateSync<Frame>> sync_;
  std::vector<CameraCounts> counts_;
  int64_t sets_ = 0;
};

}  // namespace tevir::cell
