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

/// The entry of `para` a task learns its instructions from: its own, or else the one whose
/// first training sentence (the paper's instruction) is `instruction`, the instruction the
/// task's episodes were collected with. A shared-scene task ("desk-a-drawer-open") speaks its
/// single-scene task's instruction ("Open a drawer.") and so shares that task's paraphrases and
/// text class. Throws InvalidArgument naming the task when there is neither.
std::string ParaphraseKey(const std::map<std::string, TaskParaphrases>& para,
                          const std::string& task, const std::string& instruction);

}  // namespace tevir
