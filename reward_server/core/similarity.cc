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

MultiViewLatent MeanOfFrames(const std::vector<MultiViewLatent>& frames) {
  TEVIR_THROW_UNLESS(!frames.empty(), "the mean of no frames");
  MultiViewLatent mean = frames[0];
  for (size_t f = 1; f < frames.size(); ++f) {
    TEVIR_THROW_UNLESS(frames[f].size() == mean.size(), "frame ", f, " has ", frames[f].size(),
                       " views, frame 0 has ", mean.size());
    for (size_t v = 0; v < mean.size(); ++v) {
      TEVIR_THROW_UNLESS(frames[f][v].size() == mean[v].size(), "frame ", f, " view ", v,
                         " has size ", frames[f][v].size(), ", frame 0's has ", mean[v].size());
      mean[v] += frames[f][v];
    }
  }
  for (Eigen::VectorXf& m : mean) m /= static_cast<float>(frames.size());
  return mean;
}

MultiViewLatent Subtract(const MultiViewLatent& a, const MultiViewLatent& c) {
  TEVIR_THROW_UNLESS(a.size() == c.size(), "subtracting ", c.size(), " views from ", a.size());
  MultiViewLatent out(a.size());
  for (size_t v = 0; v < a.size(); ++v) {
    TEVIR_THROW_UNLESS(a[v].size() == c[v].size(), "view ", v, ": subtracting size ", c[v].size(),
                       " from size ", a[v].size());
    out[v] = a[v] - c[v];
  }
  return out;
}

}  // namespace tevir
