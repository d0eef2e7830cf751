#include "reward_server/core/multi_view.h"

#include <cmath>
#include <set>

#include "base/check.h"

namespace tevir {

void ViewSet::Validate() const {
  TEVIR_THROW_UNLESS(!names.empty(), "a view set needs at least one view");
  TEVIR_THROW_UNLESS(names.size() == weights.size(), "view set has ", names.size(), " names but ",
                     weights.size(), " weights");
  std::set<std::string> seen;
  double sum = 0.0;
  for (size_t i = 0; i < names.size(); ++i) {
    TEVIR_THROW_UNLESS(!names[i].empty(), "view ", i, " has an empty name");
    TEVIR_THROW_UNLESS(seen.insert(names[i]).second, "view '", names[i], "' appears twice");
    TEVIR_THROW_UNLESS(std::isfinite(weights[i]) && weights[i] >= 0.0 && weights[i] <= 1e3,
                       "weight of view '", names[i], "' must be in [0, 1000], got ", weights[i]);
    sum += weights[i];
  }
  TEVIR_THROW_UNLESS(sum > 0.0, "view weights must not all be zero");
}

int ViewSet::IndexOf(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace tevir
