#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "reward_server/core/multi_view.h"

namespace tevir {

/// A linear map per view applied to latents before they are compared (a departure from the
/// paper, docs/reward.md, "Projected latents"): σ(z, ẑ_h) becomes the weighted cosine of
/// P_v z^v and P_v ẑ_h^v. Fitted by `tevir-train project` so that distances follow the task's
/// phase along expert episodes (docs/model.md, "Phase projection").
///
/// On disk (`.proj`): five text lines, `tevir-projection 1`, `views NAME...`, `shape ROWS COLS`,
/// `note TEXT` (what fitted it, one line) and `data`, then for each view in order ROWS·COLS
/// float32 values, little-endian, row-major.
struct LatentProjection {
  std::vector<std::string> views;     ///< view names, index-aligned with maps
  std::vector<Eigen::MatrixXf> maps;  ///< maps[v]: rows × cols, all the same size
  std::string note;                   ///< one line on how it was made (no newline)
  std::string source;                 ///< the file it was read from, for messages

  int rows() const { return maps.empty() ? 0 : static_cast<int>(maps[0].rows()); }
  int cols() const { return maps.empty() ? 0 : static_cast<int>(maps[0].cols()); }

  /// Throws InvalidArgument unless there is at least one view, names are unique and non-empty,
  /// every map has the same positive size and is finite.
  void Validate() const;

  /// Checks that the projection serves exactly `view_names` (same names, same order) and
  /// latents of `latent_dims[v]` values. Throws InvalidArgument naming the mismatch.
  void CheckFits(const std::vector<std::string>& view_names,
                 const std::vector<int>& latent_dims) const;

  /// P_v a^v for every view v. Throws InvalidArgument when the views or sizes do not fit.
  MultiViewLatent Apply(const MultiViewLatent& a) const;
};

/// Reads a `.proj` file; throws InvalidArgument when it is missing, truncated or malformed.
std::shared_ptr<const LatentProjection> LoadProjection(const std::string& path);

/// Writes `projection` to `path` (its Validate() must pass). Throws InvalidArgument if the file
/// cannot be written.
void SaveProjection(const LatentProjection& projection, const std::string& path);

}  // namespace tevir
