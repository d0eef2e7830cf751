#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "clients/bag/relabeler.h"
#include "clients/plot.h"
#include "idl/messages.h"

namespace tevir::bag {

/// The report of a relabel run, in its output folder: rewards.csv (per step, recorded against
/// new), report.json and report.md (per episode and in all), curves.png (recorded and new
/// totals of the first episodes).
class ReportWriter {
 public:
  /// Creates `out_dir`/rewards.csv; `curves` episodes are drawn.
  ReportWriter(std::string out_dir, int curves);

  /// Adds an episode: fills the comparison fields of `result` (returns, max |Δ|, the recorded
  /// answers by status) from the new answers (one per observation, in order, keyed as
  /// recorded), the recorded Rewards of the episode (any number per step) and the new answers'
  /// send and receive times (steady ns), and writes its CSV rows.
  void AddEpisode(RelabelEpisode* result, const std::vector<msg::Reward>& fresh,
                  const std::vector<msg::Reward>& recorded, const std::vector<int64_t>& received_ns,
                  const std::vector<int64_t>& sent_ns);

  /// Writes report.json, report.md and curves.png.
  void Finish(const RelabelSummary& summary);

 private:
  std::string out_dir_;
  int curves_;
  std::ofstream csv_;
  std::vector<clients::PlotPanel> panels_;
};

}  // namespace tevir::bag
