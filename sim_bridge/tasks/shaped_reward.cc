#include "sim_bridge/tasks/shaped_reward.h"

#include <algorithm>
#include <cmath>

namespace tevir::sim {

double Tolerance(double d, double bound, double margin) {
  if (d <= bound) return 1.0;
  const double x = (d - bound) / margin;
  return 1.0 / (1.0 + 9.0 * x * x);
}

double Hamacher(double a, double b) {
  const double denominator = a + b - a * b;
  return denominator > 0.0 ? a * b / denominator : 0.0;
}

double ShapedReward(const Vec3& tcp, const Vec3& obj, const Vec3& goal, const ShapedStart& start,
                    bool success) {
  if (success) return 10.0;
  const double reach =
      Tolerance(Norm(tcp - obj), 0.02, std::max(Norm(start.tcp - start.obj), 0.05));
  const double progress = Tolerance(Norm(obj - goal), 0.01, std::max(Norm(start.obj - goal), 0.02));
  return 2.0 * reach + 8.0 * Hamacher(reach, progress);
}

}  // namespace tevir::sim
