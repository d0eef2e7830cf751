#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace tevir {

/// One latent vector per camera view, in the order of the owning ViewSet (e.g. left, top,
/// close). Each entry is the flattened encoder output for that view.
using MultiViewLatent = std::vector<Eigen::VectorXf>;

/// The names of the views and their weights w_v in the similarity, index-aligned.
/// Invariants (checked by Validate): at least one view, unique non-empty names, every weight
/// finite and >= 0, and a positive sum.
struct ViewSet {
  std::vector<std::string> names;
  std::vector<double> weights;

  /// Throws InvalidArgument naming the broken invariant.
  void Validate() const;

  /// Index of `name`, or -1 if absent.
  int IndexOf(const std::string& name) const;

  int size() const { return static_cast<int>(names.size()); }
};

}  // namespace tevir
