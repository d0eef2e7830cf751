#pragma once

#include <optional>
#include <string>
#include <vector>

namespace tevir::clients {

/// One line of a plot, with an optional band (lo..hi, e.g. the range over seeds).
struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> lo, hi;  ///< empty, or the same length as x
};

/// One panel: a title, axis labels, its lines; y_min/y_max fix the y range (else it fits).
struct PlotPanel {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  std::optional<double> y_min, y_max;
};

/// Writes `panels` as one PNG, `columns` panels per row, each 520×320 pixels with a legend.
/// Series get the same colour by name in every panel. Throws InvalidArgument when the file
/// cannot be written.
void WritePanels(const std::string& path, const std::vector<PlotPanel>& panels, int columns = 2);

}  // namespace tevir::clients
