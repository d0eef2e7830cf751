#include "clients/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "clients/eval/metrics.h"
#include "reward_server/core/episode_metrics.h"
#include "reward_server/service/observation_decoder.h"

namespace tevir::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Fixed(const json& v, int digits = 3) {
  if (!v.is_number()) return "–";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v.get<double>());
  return buf;
}

std::vector<std::string> TasksOf(const std::vector<EpisodeSummary>& episodes) {
  std::vector<std::string> out;
  for (const EpisodeSummary& e : episodes) {
    if (std::find(out.begin(), out.end(), e.task) == out.end()) out.push_back(e.task);
  }
  return out;
}

double ReturnOf(const EpisodeSummary& e, int setting) {
  return setting < 0 ? e.ret : e.setting_returns.at(static_cast<size_t>(setting));
}

double VocOf(const EpisodeSummary& e, int setting) {
  return setting < 0 ? ValueOrderCorrelation(e.rewards)
                     : e.setting_voc.at(static_cast<size_t>(setting));
}

// Adds the metrics of the reward inside the episodes of `group` to `out` (server rewards).
void InsideEpisodeMetrics(const std::vector<const EpisodeSummary*>& group, json* out) {
  std::vector<double> errors, ratios;
  std::vector<double> unlock_fraction, expert_fraction;
  std::vector<int> fraction_counts;
  std::map<std::string, std::vector<double>> final_m;
  std::vector<double> first_sum, neighbour_sum;
  int ranged = 0;
  for (const EpisodeSummary* e : group) {
    if (!e->error.empty() || e->m.empty()) continue;
    final_m[BehaviourName(e->behaviour)].push_back(e->m.back());
    if (e->behaviour != Behaviour::kExpert) continue;
    if (e->success_step >= 1 && e->horizon >= 2) {
      const UnlockTiming u = MeasureUnlockTiming(e->m, e->horizon, e->success_step);
      errors.push_back(u.error);
      ratios.insert(ratios.end(), u.ratios.begin(), u.ratios.end());
      const auto h_count = static_cast<size_t>(e->horizon);
      if (unlock_fraction.size() < h_count) {
        unlock_fraction.resize(h_count, 0.0);
        expert_fraction.resize(h_count, 0.0);
        fraction_counts.resize(h_count, 0);
      }
      for (size_t h = 0; h < h_count; ++h) {
        unlock_fraction[h] += u.unlock_steps[h] / static_cast<double>(u.success_step);
        expert_fraction[h] += u.expert_steps[h] / static_cast<double>(u.success_step);
        ++fraction_counts[h];
      }
    }
    if (!e->range_first_to_success.empty()) {
      first_sum.resize(e->range_first_to_success.size(), 0.0);
      neighbour_sum.resize(e->range_neighbours.size(), 0.0);
      for (size_t v = 0; v < first_sum.size(); ++v) {
        first_sum[v] += e->range_first_to_success[v];
        neighbour_sum[v] += e->range_neighbours[v];
      }
      ++ranged;
    }
  }
  json& o = *out;
  o["unlock_time_error"] = Number(FiniteMean(errors));
  o["unlock_ratio_median"] = Number(Median(ratios));
  o["unlock_episodes"] = errors.size();
  for (size_t h = 0; h < unlock_fraction.size(); ++h) {
    unlock_fraction[h] /= fraction_counts[h];
    expert_fraction[h] /= fraction_counts[h];
  }
  o["unlock_fraction"] = unlock_fraction;
  o["expert_fraction"] = expert_fraction;
  o["final_m"] = json::object();
  for (Behaviour b : AllBehaviours()) {
    o["final_m"][BehaviourName(b)] = Number(FiniteMean(final_m[BehaviourName(b)]));
  }
  o["range"] = json::object();
  for (size_t v = 0; v < first_sum.size(); ++v) {
    first_sum[v] /= ranged;
    neighbour_sum[v] /= ranged;
  }
  o["range"]["first_to_success"] = first_sum;
  o["range"]["neighbours"] = neighbour_sum;
  o["range"]["episodes"] = ranged;
}

// The metrics of one group of episodes (one task, or all).
json GroupMetrics(const std::vector<const EpisodeSummary*>& group, int setting) {
  std::vector<double> scores;
  std::vector<bool> labels;
  std::vector<double> vocs;
  std::map<std::string, std::vector<double>> returns;
  std::map<std::string, std::vector<double>> successes;
  int errors = 0;
  for (const EpisodeSummary* e : group) {
    if (!e->error.empty()) {
      ++errors;
      continue;
    }
    const double r = ReturnOf(*e, setting);
    returns[BehaviourName(e->behaviour)].push_back(r);
    successes[BehaviourName(e->behaviour)].push_back(e->success ? 1.0 : 0.0);
    if (e->behaviour != Behaviour::kMismatched) {
      scores.push_back(r);
      labels.push_back(e->success);
    }
    if (e->behaviour == Behaviour::kExpert) vocs.push_back(VocOf(*e, setting));
  }
  json out;
  out["auroc"] = Number(Auroc(scores, labels));
  out["voc"] = Number(FiniteMean(vocs));
  out["returns"] = json::object();
  out["success_rate"] = json::object();
  out["episodes"] = json::object();
  for (Behaviour b : AllBehaviours()) {
    const std::string name = BehaviourName(b);
    out["returns"][name] = Number(FiniteMean(returns[name]));
    out["success_rate"][name] = Number(FiniteMean(successes[name]));
    out["episodes"][name] = returns[name].size();
  }
  out["errors"] = errors;
  if (setting < 0) InsideEpisodeMetrics(group, &out);
  return out;
}

cv::Mat ToMat(const RgbImage& image) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

void Save(const std::string& path, const cv::Mat& image) {
  TEVIR_THROW_UNLESS(cv::imwrite(path, image), "cannot write '", path, "'");
}

const std::map<std::string, cv::Scalar>& Colours() {
  static const std::map<std::string, cv::Scalar> kColours = {
      {"expert", cv::Scalar(60, 160, 40)},       // green (BGR)
      {"noisy", cv::Scalar(20, 140, 240)},       // orange
      {"random", cv::Scalar(50, 50, 210)},       // red
      {"mismatched", cv::Scalar(200, 110, 30)},  // blue
  };
  return kColours;
}

// Mean per-step reward of each behaviour of `task`, one line each.
void WriteRewardPlot(const std::string& path, const std::string& task,
                     const std::vector<EpisodeSummary>& episodes) {
  std::map<std::string, std::vector<double>> sums;
  std::map<std::string, std::vector<int>> counts;
  double y_max = 0.0, y_min = 0.0;
  size_t t_max = 1;
  for (const EpisodeSummary& e : episodes) {
    if (e.task != task || !e.error.empty()) continue;
    auto& s = sums[BehaviourName(e.behaviour)];
    auto& c = counts[BehaviourName(e.behaviour)];
    if (s.size() < e.rewards.size()) {
      s.resize(e.rewards.size(), 0.0);
      c.resize(e.rewards.size(), 0);
    }
    for (size_t t = 0; t < e.rewards.size(); ++t) {
      s[t] += e.rewards[t];
      ++c[t];
      y_max = std::max(y_max, e.rewards[t]);
      y_min = std::min(y_min, e.rewards[t]);
    }
    t_max = std::max(t_max, e.rewards.size());
  }
  if (y_max <= y_min) y_max = y_min + 1.0;
  const int w = 720, h = 360, left = 60, right = 130, top = 34, bottom = 40;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = w - left - right, ph = h - top - bottom;
  auto px = [&](double t) {
    return left + static_cast<int>(t / std::max<double>(1, t_max - 1) * pw);
  };
  auto py = [&](double y) { return top + static_cast<int>((y_max - y) / (y_max - y_min) * ph); };
  cv::rectangle(img, {left, top}, {left + pw, top + ph}, cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 4; ++k) {
    const double y = y_min + (y_max - y_min) * k / 4.0;
    cv::line(img, {left, py(y)}, {left + pw, py(y)}, cv::Scalar(225, 225, 225), 1);
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%.2f", y);
    cv::putText(img, buf, {6, py(y) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  for (int k = 0; k <= 5; ++k) {
    const double t = (t_max - 1) * k / 5.0;
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%.0f", t);
    cv::putText(img, buf, {px(t) - 8, top + ph + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, "step", {left + pw / 2 - 14, h - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, task + ": mean per-step reward", {left, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int legend_y = top + 14;
  for (Behaviour b : AllBehaviours()) {
    const std::string name = BehaviourName(b);
    if (sums.count(name) == 0) continue;
    const cv::Scalar colour = Colours().at(name);
    const auto& s = sums[name];
    const auto& c = counts[name];
    for (size_t t = 1; t < s.size(); ++t) {
      cv::line(img, {px(t - 1.0), py(s[t - 1] / c[t - 1])},
               {px(static_cast<double>(t)), py(s[t] / c[t])}, colour, 2, cv::LINE_AA);
    }
    cv::line(img, {left + pw + 10, legend_y - 4}, {left + pw + 30, legend_y - 4}, colour, 2);
    cv::putText(img, name, {left + pw + 34, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    legend_y += 20;
  }
  Save(path, img);
}

// Plan frames (one row per view) above the real frames at the step each was unlocked.
void WritePlanPlot(const std::string& path, const TaskFigure& f) {
  if (f.plan.empty()) return;
  const int n_views = static_cast<int>(f.plan[0].size());
  const int side = 96, label = 110, header = 24, gap = 12;
  const int cols = static_cast<int>(f.plan.size());
  const int w = label + cols * side;
  const int h = header + 2 * n_views * side + gap + 18;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  static const char* kViewNames[] = {"left", "top", "close"};
  auto place = [&](const RgbImage& image, int row_y, int col) {
    if (image.empty()) return;
    cv::Mat m = ToMat(image);
    cv::resize(m, m, {side, side}, 0, 0, cv::INTER_NEAREST);
    m.copyTo(img(cv::Rect(label + col * side, row_y, side, side)));
  };
  for (int c = 0; c < cols; ++c) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "h=%d", c);
    cv::putText(img, buf, {label + c * side + 30, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  for (int v = 0; v < n_views; ++v) {
    const int y = header + v * side;
    cv::putText(img, std::string("plan ") + (v < 3 ? kViewNames[v] : "?"), {6, y + side / 2},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (int c = 0; c < cols; ++c)
      place(f.plan[static_cast<size_t>(c)][static_cast<size_t>(v)], y, c);
  }
  const int real_top = header + n_views * side + gap;
  for (int v = 0; v < n_views; ++v) {
    const int y = real_top + v * side;
    cv::putText(img, std::string("real ") + (v < 3 ? kViewNames[v] : "?"), {6, y + side / 2},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (int c = 0; c < cols && c < static_cast<int>(f.real.size()); ++c) {
      if (f.real[static_cast<size_t>(c)].empty()) {
        cv::putText(img, "not reached", {label + c * side + 8, y + side / 2},
                    cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(90, 90, 90), 1, cv::LINE_AA);
        continue;
      }
      place(f.real[static_cast<size_t>(c)][static_cast<size_t>(v)], y, c);
    }
  }
  for (int c = 0; c < cols && c < static_cast<int>(f.real_steps.size()); ++c) {
    if (f.real_steps[static_cast<size_t>(c)] < 0) continue;
    char buf[32];
    std::snprintf(buf, sizeof(buf), "t=%d", f.real_steps[static_cast<size_t>(c)]);
    cv::putText(img, buf, {label + c * side + 30, h - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  Save(path, img);
}

// One small panel per task: the mean step at which each key frame unlocked (red) against the
// step where the expert reaches it (black), both as fractions of the first success T.
void WriteUnlockPlot(const std::string& path, const json& tasks) {
  std::vector<std::string> names;
  for (const auto& [task, m] : tasks.items()) {
    if (m.contains("unlock_fraction") && !m["unlock_fraction"].empty()) names.push_back(task);
  }
  if (names.empty()) return;
  const int cols = 4, pw = 200, ph = 150, margin = 36, title = 30;
  const int rows = (static_cast<int>(names.size()) + cols - 1) / cols;
  cv::Mat img(title + rows * (ph + 2 * margin), cols * (pw + 2 * margin), CV_8UC3,
              cv::Scalar(255, 255, 255));
  cv::putText(img,
              "key frame unlock step / T (red) against the expert's key frame step / T (black)",
              {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (size_t i = 0; i < names.size(); ++i) {
    const json& m = tasks[names[i]];
    const std::vector<double> u = m["unlock_fraction"], e = m["expert_fraction"];
    const int x0 = static_cast<int>(i % cols) * (pw + 2 * margin) + margin;
    const int y0 = title + static_cast<int>(i / cols) * (ph + 2 * margin) + margin / 2;
    double y_max = 1.0;
    for (double v : u) y_max = std::max(y_max, v);
    const auto px = [&](size_t h) {
      return x0 + static_cast<int>(h * pw / std::max<size_t>(1, u.size() - 1));
    };
    const auto py = [&](double v) { return y0 + ph - static_cast<int>(v / y_max * ph); };
    cv::rectangle(img, {x0, y0}, {x0 + pw, y0 + ph}, cv::Scalar(0, 0, 0), 1);
    cv::putText(img, names[i] + "  err " + Fixed(m["unlock_time_error"], 2), {x0, y0 - 4},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (size_t h = 1; h < u.size(); ++h) {
      cv::line(img, {px(h - 1), py(e[h - 1])}, {px(h), py(e[h])}, cv::Scalar(0, 0, 0), 2,
               cv::LINE_AA);
      cv::line(img, {px(h - 1), py(u[h - 1])}, {px(h), py(u[h])}, cv::Scalar(40, 40, 220), 2,
               cv::LINE_AA);
    }
    cv::putText(img, "h", {x0 + pw / 2, y0 + ph + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, Fixed(y_max, 1), {x0 - 30, y0 + 8}, cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "0", {x0 - 12, y0 + ph}, cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0),
                1, cv::LINE_AA);
  }
  Save(path, img);
}

// The range columns: σ first→success / σ neighbours per view.
std::string RangeCells(const json& m, size_t views) {
  std::string row;
  for (size_t v = 0; v < views; ++v) {
    const json& r = m["range"];
    if (r["first_to_success"].size() <= v) {
      row += " – |";
      continue;
    }
    row += " " + Fixed(r["first_to_success"][v]) + " / " + Fixed(r["neighbours"][v]) + " |";
  }
  return row;
}

// Table cells of m[key][behaviour] for the expert, noisy and random behaviours.
std::string SimBehaviourCells(const json& m, const char* key, int digits) {
  std::string row;
  for (Behaviour b : {Behaviour::kExpert, Behaviour::kNoisy, Behaviour::kRandom}) {
    row += " " + Fixed(m[key][BehaviourName(b)], digits) + " |";
  }
  return row;
}

std::string FinalMCells(const json& m) { return SimBehaviourCells(m, "final_m", 1); }

std::string ReturnsRow(const json& m) {
  std::string row;
  for (Behaviour b : AllBehaviours()) row += " " + Fixed(m["returns"][BehaviourName(b)], 2) + " |";
  return row;
}

std::string SuccessRow(const json& m) { return SimBehaviourCells(m, "success_rate", 2); }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  TEVIR_THROW_UNLESS(out.good(), "cannot write '", path, "'");
}

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

}  // namespace

EpisodeSummary Summarise(const EpisodeRecord& record) {
  EpisodeSummary s;
  s.task = record.task;
  s.seed = record.seed;
  s.behaviour = record.behaviour;
  s.text = record.text;
  s.success = record.success;
  s.ret = record.ret;
  s.error = record.error;
  s.horizon = static_cast<int>(record.plan.horizon);
  for (const StepRecord& step : record.steps) {
    s.rewards.push_back(step.total);
    s.m.push_back(step.m);
    if (s.success_step < 0 && step.success) s.success_step = static_cast<int>(step.step);
  }
  return s;
}

PlanImages PlanFrames(const msg::Plan& plan) {
  PlanImages out;
  const size_t n_views = plan.view_names.size();
  if (n_views == 0 || plan.frames.size() != plan.horizon * n_views) return out;
  for (size_t h = 0; h < plan.horizon; ++h) {
    std::vector<RgbImage> views;
    for (size_t v = 0; v < n_views; ++v) {
      const msg::Image& m = plan.frames[h * n_views + v];
      // The server's own frames: checked against their stated size only.
      views.push_back(
          DecodeView(m, {static_cast<int>(m.width), static_cast<int>(m.height), m.data.size()}));
    }
    out.push_back(std::move(views));
  }
  return out;
}

TaskFigure MakeFigure(const EpisodeRecord& record) {
  TaskFigure f;
  f.task = record.task;
  f.plan = PlanFrames(record.plan);
  const size_t horizon = f.plan.size();
  f.real.assign(horizon, {});
  f.real_steps.assign(horizon, -1);
  // Frame h is unlocked at the step whose reward reports M = h + 1 for the first time (M_t is
  // the count before the step's update; frame 0 is unlocked from the start, at step 0).
  for (const StepRecord& s : record.steps) {
    for (size_t h = 0; h < horizon; ++h) {
      if (f.real_steps[h] < 0 && s.m >= h + 1 && s.step < record.frames.size()) {
        f.real_steps[h] = static_cast<int>(s.step);
        f.real[h] = record.frames[s.step];
      }
    }
  }
  return f;
}

nlohmann::json Metrics(const std::vector<EpisodeSummary>& episodes, int setting) {
  json out;
  out["tasks"] = json::object();
  std::vector<const EpisodeSummary*> all;
  std::vector<double> task_aurocs;
  for (const std::string& task : TasksOf(episodes)) {
    std::vector<const EpisodeSummary*> group;
    for (const EpisodeSummary& e : episodes) {
      if (e.task == task) group.push_back(&e);
    }
    all.insert(all.end(), group.begin(), group.end());
    out["tasks"][task] = GroupMetrics(group, setting);
    const json& a = out["tasks"][task]["auroc"];
    if (a.is_number()) task_aurocs.push_back(a.get<double>());
  }
  out["overall"] = GroupMetrics(all, setting);
  out["overall"]["auroc_mean_over_tasks"] = Number(FiniteMean(task_aurocs));
  int expert_above_random = 0;
  for (const auto& [task, m] : out["tasks"].items()) {
    const json& e = m["returns"]["expert"];
    const json& r = m["returns"]["random"];
    if (e.is_number() && r.is_number() && e.get<double>() > r.get<double>()) ++expert_above_random;
  }
  out["overall"]["tasks_expert_above_random"] = expert_above_random;
  out["overall"]["tasks"] = out["tasks"].size();
  if (setting < 0) {
    out["overall"]["random_final_m"] = out["overall"]["final_m"]["random"];
    out["overall"]["noisy_final_m"] = out["overall"]["final_m"]["noisy"];
  }
  return out;
}

nlohmann::json InstructionMetrics(const std::vector<EpisodeSummary>& episodes,
                                  const std::vector<std::string>& scene_tasks) {
  json out;
  out["tasks"] = json::object();
  double worst_ratio = -1.0;
  bool ratio_missing = scene_tasks.empty();
  int correct = 0;
  int judged = 0;
  for (const std::string& task : scene_tasks) {
    // Per seed: the matched return and the mismatched ones, by text.
    std::map<uint64_t, double> matched;
    std::map<uint64_t, std::vector<double>> others;
    std::map<std::string, std::vector<double>> by_text;
    std::vector<double> matched_all;
    for (const EpisodeSummary& e : episodes) {
      if (e.task != task || !e.error.empty()) continue;
      if (e.behaviour == Behaviour::kExpert) {
        matched[e.seed] = e.ret;
        matched_all.push_back(e.ret);
      } else if (e.behaviour == Behaviour::kMismatched) {
        others[e.seed].push_back(e.ret);
        by_text[e.text].push_back(e.ret);
      }
    }
    json t;
    const double m = FiniteMean(matched_all);
    t["matched_return"] = Number(m);
    t["mismatched_returns"] = json::object();
    double ratio = -1.0;
    for (const auto& [text, returns] : by_text) {
      const double mean = FiniteMean(returns);
      t["mismatched_returns"][text] = Number(mean);
      if (std::isfinite(mean) && std::isfinite(m) && m != 0.0) ratio = std::max(ratio, mean / m);
    }
    t["return_ratio"] = ratio >= 0.0 ? json(ratio) : json(nullptr);
    if (ratio < 0.0) {
      ratio_missing = true;
    } else {
      worst_ratio = std::max(worst_ratio, ratio);
    }
    int task_correct = 0;
    int task_judged = 0;
    for (const auto& [seed, ret] : matched) {
      auto it = others.find(seed);
      if (it == others.end() || it->second.empty()) continue;
      ++task_judged;
      if (std::all_of(it->second.begin(), it->second.end(), [&](double r) { return ret > r; })) {
        ++task_correct;
      }
    }
    t["accuracy"] = task_judged > 0 ? json(static_cast<double>(task_correct) / task_judged)
                                    : json(nullptr);
    t["seeds"] = task_judged;
    correct += task_correct;
    judged += task_judged;
    out["tasks"][task] = t;
  }
  out["instruction_return_ratio"] = ratio_missing ? json(nullptr) : json(worst_ratio);
  out["instruction_accuracy"] =
      judged > 0 ? json(static_cast<double>(correct) / judged) : json(nullptr);
  return out;
}

nlohmann::json WriteReport(const std::string& dir, const ReportInput& input) {
  fs::create_directories(dir);
  json metrics = Metrics(input.episodes);
  json instruction;
  if (!input.scene_tasks.empty()) {
    instruction = InstructionMetrics(input.episodes, input.scene_tasks);
    metrics["overall"]["instruction_return_ratio"] = instruction["instruction_return_ratio"];
    metrics["overall"]["instruction_accuracy"] = instruction["instruction_accuracy"];
    metrics["instruction"] = instruction["tasks"];
  }
  if (input.hand_probe.is_object()) {
    metrics["overall"]["hand_probe_r2_real"] = input.hand_probe["r2_real"];
    metrics["overall"]["hand_probe_r2_plan"] = input.hand_probe["r2_plan"];
    metrics["overall"]["hand_probe"] = input.hand_probe;
  }
  json file = metrics;
  file["run"] = input.run;
  if (!input.settings.empty()) {
    file["robustness"] = json::object();
    for (size_t i = 0; i < input.settings.size(); ++i) {
      file["robustness"][input.settings[i].name()] = Metrics(input.episodes, static_cast<int>(i));
    }
  }
  file["episodes"] = json::array();
  for (const EpisodeSummary& e : input.episodes) {
    json j = {{"task", e.task},
              {"seed", e.seed},
              {"behaviour", BehaviourName(e.behaviour)},
              {"text", e.text},
              {"success", e.success},
              {"return", e.ret},
              {"voc", Number(ValueOrderCorrelation(e.rewards))}};
    if (!e.error.empty()) j["error"] = e.error;
    file["episodes"].push_back(j);
  }
  WriteText(dir + "/metrics.json", file.dump(2) + "\n");

  const std::vector<std::string> tasks = TasksOf(input.episodes);
  for (const std::string& task : tasks) {
    WriteRewardPlot(dir + "/rewards-" + task + ".png", task, input.episodes);
  }
  for (const TaskFigure& f : input.figures) WritePlanPlot(dir + "/plan-" + f.task + ".png", f);
  WriteUnlockPlot(dir + "/unlock.png", metrics["tasks"]);

  // Markdown.
  std::string md = "# TeViR reward quality\n\n";
  md += "Command: `" + input.run.value("command", std::string("tevir-eval")) + "`\n\n";
  md += "Model: " + input.run.value("model", std::string("?")) + ". Seeds " +
        std::to_string(input.run.value("first_seed", 0)) + "…" +
        std::to_string(input.run.value("first_seed", 0) + input.run.value("episodes", 0) - 1) +
        " per task and behaviour; noisy σ = " + Fixed(input.run.value("noise_sigma", 0.0), 2) +
        "; " + std::to_string(input.run.value("max_steps", 0)) + " steps per episode.\n\n";
  const json& o = metrics["overall"];
  md += "**Overall:** success AUROC " + Fixed(o["auroc"]) + " (mean over tasks " +
        Fixed(o["auroc_mean_over_tasks"]) + "), value-order correlation " + Fixed(o["voc"]) +
        ", expert return above random on " +
        std::to_string(o["tasks_expert_above_random"].get<int>()) + " of " +
        std::to_string(o["tasks"].get<size_t>()) + " tasks, " +
        std::to_string(o["errors"].get<int>()) + " episodes with errors.\n\n";
  md += "## Returns, AUROC and VOC\n\n";
  md +=
      "| task | expert | noisy | random | mismatched | AUROC | VOC | success expert | noisy | "
      "random |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& task : tasks) {
    const json& m = metrics["tasks"][task];
    md += "| " + task + " |" + ReturnsRow(m) + " " + Fixed(m["auroc"]) + " | " + Fixed(m["voc"]) +
          " |" + SuccessRow(m) + "\n";
  }
  md += "| **overall** |" + ReturnsRow(o) + " **" + Fixed(o["auroc"]) + "** | **" +
        Fixed(o["voc"]) + "** |" + SuccessRow(o) + "\n\n";
  md +=
      "Returns are sums of the per-step TeViR reward over the episode. AUROC: how well the "
      "return separates successful from failed episodes among the expert, noisy and random "
      "ones (– when all succeeded or all failed). VOC: Spearman correlation of per-step reward "
      "with time, mean over expert episodes. The mismatched column is the expert run while the "
      "server is given another task's instruction; it should fall below the expert column.\n\n";
  // Inside an episode.
  const size_t n_views = input.view_names.size();
  md += "## Inside an episode\n\n";
  md += "Unlock time error " + Fixed(o["unlock_time_error"]) + ", median u_h / e_h " +
        Fixed(o["unlock_ratio_median"]) + " (h >= 2), final M of random episodes " +
        Fixed(o["random_final_m"], 2) + " and of noisy ones " + Fixed(o["noisy_final_m"], 2);
  if (o.contains("hand_probe_r2_real")) {
    md += "; hand probe R² " + Fixed(o["hand_probe_r2_real"]) + " on held-out real frames, " +
          Fixed(o["hand_probe_r2_plan"]) + " on generated plan frames";
  }
  md += ".\n\n| task | unlock error | u/e median | final M expert | noisy | random |";
  for (size_t v = 0; v < n_views; ++v) md += " σ " + input.view_names[v] + " |";
  md += "\n|---|---|---|---|---|---|";
  for (size_t v = 0; v < n_views; ++v) md += "---|";
  md += "\n";
  for (const std::string& task : tasks) {
    const json& m = metrics["tasks"][task];
    md += "| " + task + " | " + Fixed(m["unlock_time_error"]) + " | " +
          Fixed(m["unlock_ratio_median"], 2) + " |" + FinalMCells(m) + RangeCells(m, n_views) +
          "\n";
  }
  md += "| **overall** | **" + Fixed(o["unlock_time_error"]) + "** | **" +
        Fixed(o["unlock_ratio_median"], 2) + "** |" + FinalMCells(o) + RangeCells(o, n_views) +
        "\n\n";
  md +=
      "Unlock error: the mean over key frames h = 1..H−1 of |u_h − e_h| / T, where u_h is the "
      "step at which frame h unlocked (M_t >= h + 1) and e_h = round(h·T/(H−1)) the step where "
      "the expert reaches it, T its first success; u/e: the median of u_h / e_h for h >= 2 "
      "(1 is on time, below 1 ahead of the expert). Final M: the pointer at the last step. "
      "σ per view: the cosine from the first to the success frame / between neighbouring "
      "frames, mean over successful expert episodes (a reward that tracks progress needs the "
      "first well below the second). Hand probe: a ridge map from latents to the hand's "
      "position fitted on real expert frames of even episodes, scored on the odd ones and on "
      "the generated plan frames against the expert's hand at the matching key frame "
      "step.\n\n";
  if (fs::exists(dir + "/unlock.png")) md += "![unlock timing](unlock.png)\n\n";
  if (instruction.is_object()) {
    md += "## Instructions in the shared scenes\n\n";
    md += "Largest mismatched/matched return ratio " + Fixed(o["instruction_return_ratio"]) +
          ", instruction accuracy " + Fixed(o["instruction_accuracy"]) + ".\n\n";
    md += "| task | matched return | other instructions: return | ratio | accuracy |\n";
    md += "|---|---|---|---|---|\n";
    for (const auto& [task, t] : instruction["tasks"].items()) {
      std::string cells;
      for (const auto& [text, r] : t["mismatched_returns"].items()) {
        cells += (cells.empty() ? "" : "; ") + text + " " + Fixed(r, 1);
      }
      md += "| " + task + " | " + Fixed(t["matched_return"], 1) + " | " + cells + " | " +
            Fixed(t["return_ratio"]) + " | " + Fixed(t["accuracy"], 2) + " |\n";
    }
    md +=
        "\nIn a shared scene every task starts from the same first frame, so only the "
        "instruction can tell them apart. The expert's trajectory is scored under its own "
        "instruction (matched) and under each other instruction of its scene; ratio: the "
        "largest mismatched mean over the matched mean (≤ 0.8 is the target); accuracy: the "
        "share of seeds where the matched instruction scores the episode highest.\n\n";
  }
  if (!input.settings.empty()) {
    md += "## Robustness: perturbed plans\n\n";
    md +=
        "Each episode above is rescored offline against its plan perturbed as the paper does "
        "(the generated frames only), with the server's encoder and per-task parameters. "
        "`clean` is the unperturbed plan rescored the same way.\n\n";
    md +=
        "| setting | AUROC | VOC | expert | noisy | random | mismatched "
        "|\n|---|---|---|---|---|---|---|\n";
    for (const auto& s : input.settings) {
      const json& m = file["robustness"][s.name()]["overall"];
      md += "| " + s.name() + " | " + Fixed(m["auroc"]) + " | " + Fixed(m["voc"]) + " |" +
            ReturnsRow(m) + "\n";
    }
    md += "\n";
  }
  md += "## Per-step rewards and plans\n\n";
  for (const std::string& task : tasks) {
    md += "### " + task + "\n\n![rewards](rewards-" + task + ".png)\n\n";
    if (fs::exists(dir + "/plan-" + task + ".png")) {
      md += "![plan and real frames](plan-" + task + ".png)\n\n";
    }
  }
  WriteText(dir + "/report.md", md);

  // HTML: the same, for a browser.
  std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>TeViR reward report</title>"
      "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:"
      "collapse}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}td:first-child{text-"
      "align:left}img{max-width:100%}</style></head><body>\n<h1>TeViR reward report</h1>\n";
  html += "<p><code>" + HtmlEscape(input.run.value("command", std::string("tevir-eval"))) +
          "</code></p>\n<p>Model: " + HtmlEscape(input.run.value("model", std::string("?"))) +
          "</p>\n";
  html +=
      "<table><tr><th>task</th><th>expert</th><th>noisy</th><th>random</th><th>mismatched</th>"
      "<th>AUROC</th><th>VOC</th></tr>\n";
  for (const std::string& task : tasks) {
    const json& m = metrics["tasks"][task];
    html += "<tr><td>" + task + "</td>";
    for (Behaviour b : AllBehaviours())
      html += "<td>" + Fixed(m["returns"][BehaviourName(b)], 2) + "</td>";
    html += "<td>" + Fixed(m["auroc"]) + "</td><td>" + Fixed(m["voc"]) + "</td></tr>\n";
  }
  html += "</table>\n";
  html +=
      "<h2>Inside an episode</h2>\n<table><tr><th>task</th><th>unlock error</th><th>u/e "
      "median</th><th>final M expert</th><th>noisy</th><th>random</th></tr>\n";
  for (const std::string& task : tasks) {
    const json& m = metrics["tasks"][task];
    html += "<tr><td>" + task + "</td><td>" + Fixed(m["unlock_time_error"]) + "</td><td>" +
            Fixed(m["unlock_ratio_median"], 2) + "</td>";
    for (Behaviour b : {Behaviour::kExpert, Behaviour::kNoisy, Behaviour::kRandom})
      html += "<td>" + Fixed(m["final_m"][BehaviourName(b)], 1) + "</td>";
    html += "</tr>\n";
  }
  html += "</table>\n";
  if (o.contains("hand_probe_r2_real")) {
    html += "<p>Hand probe R²: " + Fixed(o["hand_probe_r2_real"]) + " on held-out real frames, " +
            Fixed(o["hand_probe_r2_plan"]) + " on generated plan frames.</p>\n";
  }
  if (fs::exists(dir + "/unlock.png"))
    html += "<p><img src=\"unlock.png\" alt=\"unlock timing\"></p>\n";
  if (instruction.is_object()) {
    html += "<h2>Instructions in the shared scenes</h2>\n<p>Largest mismatched/matched return "
            "ratio " +
            Fixed(o["instruction_return_ratio"]) + ", instruction accuracy " +
            Fixed(o["instruction_accuracy"]) +
            ".</p>\n<table><tr><th>task</th><th>matched</th><th>ratio</th><th>accuracy</th></tr>\n";
    for (const auto& [task, t] : instruction["tasks"].items()) {
      html += "<tr><td>" + task + "</td><td>" + Fixed(t["matched_return"], 1) + "</td><td>" +
              Fixed(t["return_ratio"]) + "</td><td>" + Fixed(t["accuracy"], 2) + "</td></tr>\n";
    }
    html += "</table>\n";
  }
  for (const std::string& task : tasks) {
    html +=
        "<h2>" + task + "</h2>\n<p><img src=\"rewards-" + task + ".png\" alt=\"rewards\"></p>\n";
    if (fs::exists(dir + "/plan-" + task + ".png")) {
      html +=
          "<p>Plan frames (top) against the real frames at the step the expert unlocked each "
          "(bottom):</p>\n<p><img src=\"plan-" +
          task + ".png\" alt=\"plan\"></p>\n";
    }
  }
  html += "</body></html>\n";
  WriteText(dir + "/report.html", html);
  return file;
}

}  // namespace tevir::eval
