#pragma once

#include <string>
#include <vector>

namespace tevir {

/// Writes a training-loss curve as a PNG (log-scale loss against step, the raw values in grey
/// and their running mean in blue). Throws InvalidArgument if the file cannot be written.
void WriteLossPlot(const std::string& path, const std::string& title,
                   const std::vector<double>& losses);

}  // namespace tevir
