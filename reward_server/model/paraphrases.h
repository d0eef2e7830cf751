#pragma once

#include <map>
#include <string>
#include <vector>

namespace tevir {

/// The instructions a text encoder learns from: per task, training paraphrases (the first is
/// the paper's instruction) and held-out ones that training never sees (models/text/).
struct TaskParaphrases {
  std::vector<std::string> train;
  std::vector<std::string> heldout;
};

/// Reads models/text/paraphrases.json. Throws InvalidArgument (naming the file and task) for a
/// malformed file, a task with fewer than `min_train` training paraphrases, or a sentence
/// that appears twice.
std::map<std::string, TaskParaphrases> LoadParaphrases(const std::string& path, int min_train = 10);

}  // namespace tevir
