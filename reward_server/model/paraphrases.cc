#include "reward_server/model/paraphrases.h"

#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "base/check.h"

namespace tevir {

std::map<std::string, TaskParaphrases> LoadParaphrases(const std::string& path, int min_train) {
  std::ifstream in(path);
  TEVIR_THROW_UNLESS(in.good(), "cannot open paraphrase file '", path, "'");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    TEVIR_THROW_UNLESS(false, "'", path, "' is not valid JSON: ", e.what());
  }
  TEVIR_THROW_UNLESS(j.contains("tasks") && j["tasks"].is_object(), "'", path,
                     "' has no \"tasks\" object");
  std::map<std::string, TaskParaphrases> out;
  std::set<std::string> seen;
  for (const auto& [task, entry] : j["tasks"].items()) {
    TaskParaphrases p;
    for (const char* part : {"train", "heldout"}) {
      TEVIR_THROW_UNLESS(entry.contains(part) && entry[part].is_array(), "'", path, "' task '",
                         task, "' has no \"", part, "\" array");
      for (const auto& s : entry[part]) {
        TEVIR_THROW_UNLESS(s.is_string() && !s.get<std::string>().empty(), "'", path, "' task '",
                           task, "': a ", part, " entry is not a sentence");
        const std::string sentence = s.get<std::string>();
        TEVIR_THROW_UNLESS(seen.insert(sentence).second, "'", path, "': \"", sentence,
                           "\" appears twice");
        (std::string(part) == "train" ? p.train : p.heldout).push_back(sentence);
      }
    }
    TEVIR_THROW_UNLESS(static_cast<int>(p.train.size()) >= min_train, "'", path, "' task '", task,
                       "' has ", p.train.size(), " training paraphrases, needs ", min_train);
    out.emplace(task, std::move(p));
  }
  return out;
}

std::string ParaphraseKey(const std::map<std::string, TaskParaphrases>& para,
                          const std::string& task, const std::string& instruction) {
  if (para.count(task)) return task;
  for (const auto& [key, p] : para) {
    if (!p.train.empty() && p.train.front() == instruction) return key;
  }
  TEVIR_THROW_UNLESS(false, "no paraphrases for task '", task, "' nor for its instruction \"",
                     instruction, "\"");
  return "";
}

}  // namespace tevir
