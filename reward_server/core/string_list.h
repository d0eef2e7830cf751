#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace tevir {

/// The non-empty items of a `separator`-separated list ("a,b,,c" → a, b, c), for command-line
/// options such as task or topic lists.
inline std::vector<std::string> SplitList(const std::string& text, char separator = ',') {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, separator)) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace tevir
