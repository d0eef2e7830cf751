#include "clients/bag/relabel_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/bag/bag_topics.h"

namespace tevir::bag {
namespace {

std::string Num(double v, int digits = 6) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

std::string Statuses(const std::map<std::string, int64_t>& counts) {
  std::string out;
  for (const auto& [name, n] : counts)
    out += (out.empty() ? "" : ", ") + name + " " + std::to_string(n);
  return out.empty() ? "none" : out;
}

nlohmann::json EpisodeJson(const RelabelEpisode& e) {
  return {{"source", e.source},
          {"episode", e.episode},
          {"task_name", e.task_name},
          {"text", e.text},
          {"steps", e.steps},
          {"old_return", e.old_return},
          {"new_return", e.new_return},
          {"max_abs_delta", e.max_abs_delta},
          {"old_rewards", e.old_rewards},
          {"old_status", e.old_status},
          {"new_status", e.new_status},
          {"attempts", e.attempts},
          {"busy_retries", e.busy_retries},
          {"timeouts", e.timeouts},
          {"plan_changes", e.plan_changes},
          {"plan", e.plan},
          {"skipped", e.skipped}};
}

}  // namespace

ReportWriter::ReportWriter(std::string out_dir, int curves)
    : out_dir_(std::move(out_dir)), curves_(curves), csv_(out_dir_ + "/rewards.csv") {
  TEVIR_THROW_UNLESS(csv_.good(), "cannot write ", out_dir_, "/rewards.csv");
  csv_ << "source,episode,step,old_status,old_total,old_dist,old_prog,old_expl,new_status,"
          "new_total,new_dist,new_prog,new_expl,new_h_star,new_m,latency_ms\n";
}

void ReportWriter::AddEpisode(RelabelEpisode* result, const std::vector<msg::Reward>& fresh,
                              const std::vector<msg::Reward>& recorded,
                              const std::vector<int64_t>& received_ns,
                              const std::vector<int64_t>& sent_ns) {
  // The recorded answer of each step: its OK one if any (a client that retried after BUSY
  // recorded both), else the last.
  std::map<uint32_t, const msg::Reward*> old_of_step;
  for (const msg::Reward& r : recorded) {
    ++result->old_status[msg::StatusName(r.status)];
    const msg::Reward*& slot = old_of_step[r.step];
    if (slot == nullptr || slot->status != msg::Status::kOk) slot = &r;
  }
  result->old_rewards = static_cast<int64_t>(old_of_step.size());
  for (const auto& [step, r] : old_of_step)
    if (r->status == msg::Status::kOk) result->old_return += r->total;

  clients::PlotSeries old_line{"recorded", {}, {}, {}, {}};
  clients::PlotSeries new_line{"relabelled", {}, {}, {}, {}};
  for (size_t i = 0; i < fresh.size(); ++i) {
    const msg::Reward& n = fresh[i];
    const bool n_ok = n.status == msg::Status::kOk;
    if (n_ok) {
      result->new_return += n.total;
      new_line.x.push_back(n.step);
      new_line.y.push_back(n.total);
    }
    const auto it = old_of_step.find(n.step);
    const msg::Reward* o = it == old_of_step.end() ? nullptr : it->second;
    const bool o_ok = o != nullptr && o->status == msg::Status::kOk;
    if (o_ok && n_ok)
      result->max_abs_delta = std::max(result->max_abs_delta, std::abs(n.total - o->total));
    csv_ << CsvQuote(result->source) << ',' << result->episode << ',' << n.step << ','
         << (o ? msg::StatusName(o->status) : "") << ',' << (o_ok ? Num(o->total, 17) : "") << ','
         << (o_ok ? Num(o->dist, 17) : "") << ',' << (o_ok ? Num(o->prog, 17) : "") << ','
         << (o_ok ? Num(o->expl, 17) : "") << ',' << msg::StatusName(n.status) << ','
         << (n_ok ? Num(n.total, 17) : "") << ',' << (n_ok ? Num(n.dist, 17) : "") << ','
         << (n_ok ? Num(n.prog, 17) : "") << ',' << (n_ok ? Num(n.expl, 17) : "") << ',' << n.h_star
         << ',' << n.m << ',' << Num(static_cast<double>(received_ns[i] - sent_ns[i]) * 1e-6, 4)
         << '\n';
  }
  for (const auto& [step, r] : old_of_step) {
    if (r->status != msg::Status::kOk) continue;
    old_line.x.push_back(step);
    old_line.y.push_back(r->total);
  }
  if (static_cast<int>(panels_.size()) < curves_) {
    panels_.push_back(clients::PlotPanel{
        result->source + "#" + std::to_string(result->episode) + " " + result->task_name,
        "step",
        "reward (total)",
        {old_line, new_line},
        {},
        {}});
  }
  csv_.flush();
}

void ReportWriter::Finish(const RelabelSummary& s) {
  nlohmann::json episodes = nlohmann::json::array();
  for (const RelabelEpisode& e : s.results) episodes.push_back(EpisodeJson(e));
  const nlohmann::json j = {{"bag", s.bag},
                            {"model_id", s.model_id},
                            {"server_id", s.server_id},
                            {"parallel", s.parallel},
                            {"window", s.window},
                            {"observations", s.observations},
                            {"answered", s.answered},
                            {"episodes", s.episodes},
                            {"episodes_done", s.episodes_done},
                            {"busy_retries", s.busy_retries},
                            {"restarts", s.restarts},
                            {"write_retries", s.write_retries},
                            {"seconds", s.seconds},
                            {"observations_per_s", s.observations_per_s},
                            {"interrupted", s.interrupted},
                            {"new_status", s.new_status},
                            {"results", episodes}};
  std::ofstream(out_dir_ + "/report.json") << j.dump(2) << "\n";

  std::ofstream md(out_dir_ + "/report.md");
  md << "# Relabel report\n\n"
     << "- new bag: `" << s.bag << "`\n"
     << "- server: " << s.server_id << ", model `" << s.model_id << "`\n"
     << "- " << s.episodes_done << " of " << s.episodes << " episodes, " << s.answered << " of "
     << s.observations << " observations answered" << (s.interrupted ? " (interrupted)" : "")
     << "\n"
     << "- " << Num(s.seconds, 4)
     << " s from the first observation sent to the last answer: " << Num(s.observations_per_s, 4)
     << " observations/s, " << s.parallel << " episodes at once, window " << s.window << "\n"
     << "- final answers: " << Statuses(s.new_status)
     << "; BUSY answers retried: " << s.busy_retries
     << "; episode attempts started again: " << s.restarts
     << "; observation writes retried: " << s.write_retries << "\n\n"
     << "| episode | task | steps | recorded return | new return | max abs Δ | new answers | "
        "recorded answers | attempts | BUSY retried |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RelabelEpisode& e : s.results) {
    md << "| " << e.source << "#" << e.episode << " | " << e.task_name << " | " << e.steps << " | ";
    if (!e.skipped.empty()) {
      md << "skipped: " << e.skipped << " | | | | | | |\n";
      continue;
    }
    md << Num(e.old_return, 6) << " | " << Num(e.new_return, 6) << " | " << Num(e.max_abs_delta, 3)
       << " | " << Statuses(e.new_status) << " | " << Statuses(e.old_status) << " | " << e.attempts
       << " | " << e.busy_retries << " |\n";
  }
  if (!panels_.empty()) {
    clients::WritePanels(out_dir_ + "/curves.png", panels_, 2);
    md << "\n![recorded and relabelled rewards](curves.png)\n";
  }
}

}  // namespace tevir::bag
