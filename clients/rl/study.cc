#include "clients/rl/study.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/child_peer.h"
#include "clients/plot.h"
#include "clients/rl/reward_mode.h"
#include "clients/rl/trainer.h"
#include "base/yaml_read.h"
#include "sim_bridge/tasks/task.h"

namespace tevir::rl {

using clients::PlotPanel;
using clients::PlotSeries;
using clients::WritePanels;
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool CellFinished(const std::string& out_dir, const StudyCell& c) {
  std::ifstream in(out_dir + "/" + c.Dir() + "/summary.json");
  if (!in) return false;
  try {
    const json s = json::parse(in);
    return s.value("finished", false) && s.value("env_steps", int64_t{0}) >= c.env_steps;
  } catch (const std::exception&) {
    return false;
  }
}

std::vector<std::string> TrainArgs(const StudyOptions& o, const StudyCell& c) {
  std::vector<std::string> a = {o.executable,   "train",
                                "--config",     o.rl_config,
                                "--task",       c.task,
                                "--mode",       c.mode,
                                "--seed",       std::to_string(c.seed),
                                "--steps",      std::to_string(c.env_steps),
                                "--out",        o.out_dir + "/" + c.Dir(),
                                "--resume",     "--server-config",
                                o.server_config};
  if (!o.bundle.empty()) {
    a.push_back("--bundle");
    a.push_back(o.bundle);
  }
  if (c.progress_feature) a.push_back("--progress-feature");
  if (c.normalize_reward) a.push_back("--normalize-reward");
  if (c.beta >= 0) {
    a.push_back("--beta");
    a.push_back(std::to_string(c.beta));
  }
  return a;
}

}  // namespace

std::string StudyCell::Variant() const {
  std::string v = mode + (progress_feature ? "+M" : "") + (normalize_reward ? "/norm" : "");
  if (beta >= 0) {
    char b[32];
    std::snprintf(b, sizeof(b), "/beta=%g", beta);
    v += b;
  }
  return v;
}

std::string StudyCell::Dir() const {
  std::string v = mode + (progress_feature ? "+M" : "") + (normalize_reward ? "-norm" : "");
  if (beta >= 0) v += "-beta" + std::to_string(beta).substr(0, 6);
  return "cells/" + task + "/" + v + "/seed-" + std::to_string(seed);
}

std::vector<StudyCell> LoadStudyPlan(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "cannot read study plan '", path, "': ", e.what());
  }
  CheckYamlKeys(root, {"steps", "cells"}, path);
  int64_t steps = 100000;
  ReadYaml(root, "steps", &steps, path);
  TEVIR_THROW_UNLESS(root["cells"] && root["cells"].IsSequence(), path, ": 'cells' must be a list");
  std::vector<StudyCell> cells;
  std::set<std::string> seen;
  int index = 0;
  for (const YAML::Node& n : root["cells"]) {
    const std::string where = path + " cells[" + std::to_string(index++) + "]";
    CheckYamlKeys(
        n, {"tasks", "mode", "seeds", "steps", "progress_feature", "normalize_reward", "beta"},
        where);
    std::vector<std::string> tasks;
    std::vector<uint64_t> seeds;
    StudyCell proto;
    proto.env_steps = steps;
    ReadYaml(n, "tasks", &tasks, where);
    ReadYaml(n, "mode", &proto.mode, where);
    ReadYaml(n, "seeds", &seeds, where);
    ReadYaml(n, "steps", &proto.env_steps, where);
    ReadYaml(n, "progress_feature", &proto.progress_feature, where);
    ReadYaml(n, "normalize_reward", &proto.normalize_reward, where);
    ReadYaml(n, "beta", &proto.beta, where);
    TEVIR_THROW_UNLESS(!tasks.empty() && !seeds.empty(), where, ": needs tasks and seeds");
    ParseRewardMode(proto.mode);
    TEVIR_THROW_UNLESS(proto.env_steps >= 1, where, ": steps must be >= 1");
    for (const std::string& t : tasks) {
      sim::ParseTaskList(t);
      for (uint64_t s : seeds) {
        StudyCell c = proto;
        c.task = t;
        c.seed = s;
        TEVIR_THROW_UNLESS(seen.insert(c.Dir()).second, where, ": ", c.Dir(), " comes twice");
        cells.push_back(c);
      }
    }
  }
  return cells;
}

int RunStudy(const StudyOptions& o, const std::atomic<bool>* stop) {
  const std::vector<StudyCell> cells = LoadStudyPlan(o.plan_path);
  fs::create_directories(o.out_dir);
  TEVIR_THROW_UNLESS(o.parallel >= 1, "--parallel must be >= 1");
  std::deque<StudyCell> todo;
  for (const StudyCell& c : cells) {
    if (!o.report_only && !CellFinished(o.out_dir, c)) todo.push_back(c);
  }
  const size_t total = todo.size();
  std::printf("tevir-rl study: %zu cells, %zu to run, %d at a time\n", cells.size(), total,
              o.parallel);
  struct Running {
    StudyCell cell;
    std::unique_ptr<clients::ChildPeer> child;
    std::chrono::steady_clock::time_point start;
  };
  std::vector<Running> running;
  size_t done = 0;
  int failures = 0;
  const auto study_start = std::chrono::steady_clock::now();
  while (!todo.empty() || !running.empty()) {
    const bool stopping = stop != nullptr && stop->load();
    while (!stopping && !todo.empty() && static_cast<int>(running.size()) < o.parallel) {
      Running r{todo.front(), nullptr, std::chrono::steady_clock::now()};
      todo.pop_front();
      fs::create_directories(o.out_dir + "/" + r.cell.Dir());
      r.child = std::make_unique<clients::ChildPeer>(TrainArgs(o, r.cell),
                                                     o.out_dir + "/" + r.cell.Dir() + "/train.log");
      std::printf("tevir-rl study: started %s (log %s/train.log)\n", r.cell.Dir().c_str(),
                  (o.out_dir + "/" + r.cell.Dir()).c_str());
      std::fflush(stdout);
      running.push_back(std::move(r));
    }
    if (stopping) {
      // Each cell checkpoints at the end of its episodes in flight.
      for (Running& r : running) r.child->Stop(std::chrono::seconds(120));
      std::printf("tevir-rl study: stopped; run it again to go on\n");
      WriteStudyReport(o.out_dir, cells);
      return 3;
    }
    for (auto it = running.begin(); it != running.end();) {
      if (it->child->Running()) {
        ++it;
        continue;
      }
      ++done;
      const double minutes =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - it->start).count() /
          60.0;
      const int code = it->child->exit_code().value_or(-1);
      if (code != 0) ++failures;
      if (code == 0 && CellFinished(o.out_dir, it->cell)) {
        // A finished cell needs no checkpoint (its replay buffer alone is megabytes).
        fs::remove_all(o.out_dir + "/" + it->cell.Dir() + "/checkpoint");
      }
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - study_start).count();
      std::printf("tevir-rl study: [%zu/%zu] %s %s in %.1f min (exit %d)%s; ETA %.0f min\n", done,
                  total, it->cell.Dir().c_str(), code == 0 ? "finished" : "FAILED", minutes, code,
                  code == 0 ? "" : (" — see " + it->child->log_path()).c_str(),
                  done < total ? elapsed / done * (total - done) / 60.0 : 0.0);
      std::fflush(stdout);
      it = running.erase(it);
      WriteStudyReport(o.out_dir, cells);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  WriteStudyReport(o.out_dir, cells);
  std::printf("tevir-rl study: report in %s/study.md\n", o.out_dir.c_str());
  return failures == 0 ? 0 : 1;
}

void WriteStudyReport(const std::string& out_dir, const std::vector<StudyCell>& cells) {
  // Gather: task → variant → seed → rows.
  std::map<std::string, std::map<std::string, std::map<uint64_t, std::vector<EvalRow>>>> runs;
  std::map<std::string, std::map<std::string, std::map<uint64_t, double>>> run_wall;
  std::vector<std::string> task_order, variant_order;
  for (const StudyCell& c : cells) {
    if (std::find(task_order.begin(), task_order.end(), c.task) == task_order.end())
      task_order.push_back(c.task);
    if (std::find(variant_order.begin(), variant_order.end(), c.Variant()) == variant_order.end())
      variant_order.push_back(c.Variant());
    std::vector<EvalRow> rows;
    try {
      rows = ReadMetrics(out_dir + "/" + c.Dir() + "/metrics.jsonl");
    } catch (const std::exception&) {
      continue;
    }
    if (rows.empty()) continue;
    runs[c.task][c.Variant()][c.seed] = rows;
    run_wall[c.task][c.Variant()][c.seed] = rows.back().wall_s;
  }
  json summary = {{"tasks", json::object()}};
  std::ofstream md(out_dir + "/study.md");
  md << "# tevir-rl study\n\n"
     << "SAC on the sim's low-dimensional state; the reward of the tevir modes comes only from "
        "the camera images, through tevir-server. Final success: the last evaluation's success "
        "rate (Meta-World's rule, deterministic actor, held-out seeds ≥ 5000), one value per "
        "seed. A run still in progress shows its latest evaluation and its env steps.\n\n"
     << "| task | variant | seeds | env steps | final success (per seed) | mean | TeViR return | "
        "shaped return | final M | minutes per run |\n|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<PlotPanel> success_panels, return_panels;
  for (const std::string& task : task_order) {
    PlotPanel sp{task + ": success", "env steps", "success rate", {}, 0.0, 1.0};
    PlotPanel rp{task + ": TeViR return", "env steps", "return", {}, {}, {}};
    for (const std::string& variant : variant_order) {
      auto tv = runs[task].find(variant);
      if (tv == runs[task].end()) continue;
      std::vector<double> finals;
      int64_t min_steps = -1;
      double tevir = 0, shaped = 0, final_m = 0, wall = 0;
      std::string per_seed;
      for (const auto& [seed, rows] : tv->second) {
        const EvalRow& last = rows.back();
        finals.push_back(last.success_rate);
        min_steps = min_steps < 0 ? last.env_steps : std::min(min_steps, last.env_steps);
        tevir += last.tevir_return;
        shaped += last.shaped_return;
        final_m += last.final_m;
        wall += run_wall[task][variant][seed];
        char buf[32];
        std::snprintf(buf, sizeof(buf), "%s%.2f", per_seed.empty() ? "" : ", ", last.success_rate);
        per_seed += buf;
      }
      const double n = static_cast<double>(finals.size());
      double mean = 0;
      for (double f : finals) mean += f;
      mean /= n;
      char line[512];
      std::snprintf(line, sizeof(line),
                    "| %s | %s | %zu | %lld | %s | %.2f | %.1f | %.1f | %.2f | %.0f |\n",
                    task.c_str(), variant.c_str(), finals.size(), static_cast<long long>(min_steps),
                    per_seed.c_str(), mean, tevir / n, shaped / n, final_m / n, wall / n / 60.0);
      md << line;
      summary["tasks"][task][variant] = {{"env_steps", min_steps}, {"final_success", finals}};
      // Curves: mean and range over seeds at each evaluation all seeds have reached.
      PlotSeries s{variant, {}, {}, {}, {}}, r{variant, {}, {}, {}, {}};
      size_t common = SIZE_MAX;
      for (const auto& [seed, rows] : tv->second) common = std::min(common, rows.size());
      for (size_t i = 0; i < common; ++i) {
        double sm = 0, slo = 1e9, shi = -1e9, rm = 0, rlo = 1e9, rhi = -1e9, x = 0;
        for (const auto& [seed, rows] : tv->second) {
          x += rows[i].env_steps / n;
          sm += rows[i].success_rate / n;
          slo = std::min(slo, rows[i].success_rate);
          shi = std::max(shi, rows[i].success_rate);
          rm += rows[i].tevir_return / n;
          rlo = std::min(rlo, rows[i].tevir_return);
          rhi = std::max(rhi, rows[i].tevir_return);
        }
        s.x.push_back(x);
        s.y.push_back(sm);
        s.lo.push_back(slo);
        s.hi.push_back(shi);
        r.x.push_back(x);
        r.y.push_back(rm);
        r.lo.push_back(rlo);
        r.hi.push_back(rhi);
      }
      sp.series.push_back(s);
      rp.series.push_back(r);
    }
    if (!sp.series.empty()) {
      success_panels.push_back(sp);
      return_panels.push_back(rp);
    }
  }
  md << "\nCurves: success.png and tevir-return.png (mean over seeds, band: min to max).\n\n"
     << "![success](success.png)\n\n![TeViR return](tevir-return.png)\n";
  std::ofstream(out_dir + "/summary.json") << summary.dump(1) << "\n";
  if (!success_panels.empty()) {
    WritePanels(out_dir + "/success.png", success_panels, 2);
    WritePanels(out_dir + "/tevir-return.png", return_panels, 2);
  }
}

}  // namespace tevir::rl
