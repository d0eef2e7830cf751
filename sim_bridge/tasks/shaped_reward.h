#pragma once

#include "sim_bridge/tasks/task.h"

namespace tevir::sim {

/// dm_control's tolerance with Meta-World's "long_tail" sigmoid: 1 for d <= bound, and
/// 1 / (1 + (3 x)²) with x = (d - bound) / margin beyond it (0.1 at one margin out).
/// margin must be > 0.
double Tolerance(double d, double bound, double margin);

/// The Hamacher product a·b / (a + b - a·b) (0 when both are 0), Meta-World's soft AND.
double Hamacher(double a, double b);

/// Where an episode started: the fingertip centre and the object point at reset (world metres).
struct ShapedStart {
  Vec3 tcp{};
  Vec3 obj{};
};

/// The dense hand-written reward the RL study uses as its upper-bound reference (docs/rl.md),
/// in the style of Meta-World v2's rewards (reach, then object progress), one formula for all
/// eleven tasks, in [0, 10]:
///   reach    = Tolerance(|tcp - obj|, 0.02, max(|tcp0 - obj0|, 0.05))
///   progress = Tolerance(|obj - goal|, 0.01, max(|obj0 - goal|, 0.02))
///   shaped   = 10 on success, else 2·reach + 8·Hamacher(reach, progress).
/// `tcp` is the fingertip centre, `obj` the task's object point (Task::ObjectPos), `goal` its
/// goal (Task::GoalPos).
double ShapedReward(const Vec3& tcp, const Vec3& obj, const Vec3& goal, const ShapedStart& start,
                    bool success);

}  // namespace tevir::sim
