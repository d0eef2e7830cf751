#include "reward_server/core/similarity.h"

#include <cmath>

#include "base/check.h"

namespace tevir {

double Cosine(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  TEVIR_THROW_UNLESS(a.size() == b.size(), "cosine of vectors of different sizes: ", a.size(),
                     " and ", b.size());
  double dot = 0.0;
  double na = 0.0;
  double nb = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double x = a[i];
    const double y = b[i];
    dot += x * y;
    na += x * x;
    nb += y * y;
  }
  if (na == 0.0 || nb == 0.0) return 0.0;
  return dot / (std::sqrt(na) * std::sqrt(nb));
}

double ViewSimilarity(const MultiViewLatent& a, const MultiViewLatent& b,
                      const std::vector<double>& weights) {
  TEVIR_THROW_UNLESS(a.size() == b.size() && a.size() == weights.size(),
                     "similarity over mismatched views: ", a.size(), " vs ", b.size(), " with ",
                     weights.size(), " weights");
  double num = 0.0;
  double den = 0.0;
  for (size_t v = 0; v < a.size(); ++v) {
    num += weights[v] * Cosine(a[v], b[v]);
    den += weights[v];
  }
  TEVIR_THROW_UNLESS(den > 0.0, "view weights sum to zero");
  return num / den;
}

}  // namespace tevir
