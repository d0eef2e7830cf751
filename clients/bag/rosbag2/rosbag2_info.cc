#include "clients/bag/rosbag2/rosbag2_info.h"

#include <cstdio>
#include <ctime>
#include <filesystem>

#include <nlohmann/json.hpp>

namespace tevir::bag::rosbag2 {
namespace {

namespace fs = std::filesystem;

// "1700000000.123456789 s (2023-11-14 22:13:20.123 UTC)".
std::string Timestamp(int64_t ns) {
  const int64_t s = ns >= 0 ? ns / 1000000000 : -((-ns + 999999999) / 1000000000);
  const int64_t frac = ns - s * 1000000000;
  char buf[96];
  std::tm tm{};
  const std::time_t t = static_cast<std::time_t>(s);
  if (gmtime_r(&t, &tm) != nullptr) {
    char date[32];
    std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M:%S", &tm);
    std::snprintf(buf, sizeof(buf), "%lld.%09lld s (%s.%03lld UTC)", static_cast<long long>(s),
                  static_cast<long long>(frac), date, static_cast<long long>(frac / 1000000));
  } else {
    std::snprintf(buf, sizeof(buf), "%lld.%09lld s", static_cast<long long>(s),
                  static_cast<long long>(frac));
  }
  return buf;
}

std::string FileSize(const std::string& path) {
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  if (ec) return "size unknown";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f MB", static_cast<double>(bytes) / 1e6);
  return buf;
}

std::string StorageLine(const Rosbag2Reader& r) {
  std::string s = r.storage_identifier();
  if (!r.mcap_profile().empty() || r.storage_identifier() == "mcap") {
    s += " (profile '" + r.mcap_profile() + "')";
  }
  s += r.has_metadata_file() ? ", metadata version " + std::to_string(r.metadata_version())
                             : ", no metadata.yaml (derived from the storage)";
  return s;
}

}  // namespace

std::string QosColumn(const std::vector<QosProfile>& profiles) {
  if (profiles.empty()) return "-";
  std::string s;
  for (const QosProfile& q : profiles) s += (s.empty() ? "" : ", ") + QosSummary(q);
  return s;
}

std::string Rosbag2InfoText(const Rosbag2Reader& r) {
  std::string out;
  char line[512];
  out += "bag:       " + r.path() + " (rosbag2)\n";
  out += "storage:   " + StorageLine(r) + "\n";
  for (size_t i = 0; i < r.files().size(); ++i) {
    out += std::string(i == 0 ? "files:     " : "           ") +
           fs::path(r.files()[i]).filename().string() + " (" + FileSize(r.files()[i]) + ")\n";
  }
  out += "messages:  " + std::to_string(r.message_count()) + "\n";
  out += "start:     " + Timestamp(r.start_ns()) + "\n";
  std::snprintf(line, sizeof(line), "duration:  %.3f s\n",
                static_cast<double>(r.duration_ns()) * 1e-9);
  out += line;
  std::snprintf(line, sizeof(line), "%-32s %-32s %9s  %s\n", "topic", "type", "count", "qos");
  out += line;
  for (const Rosbag2Topic& t : r.topics()) {
    std::snprintf(line, sizeof(line), "%-32s %-32s %9llu  ", t.metadata.name.c_str(),
                  t.metadata.type.c_str(), static_cast<unsigned long long>(t.message_count));
    out += line + QosColumn(t.metadata.qos) + "\n";
  }
  return out;
}

std::string Rosbag2InfoJson(const Rosbag2Reader& r) {
  nlohmann::json topics = nlohmann::json::array();
  for (const Rosbag2Topic& t : r.topics()) {
    nlohmann::json qos = nlohmann::json::array();
    for (const QosProfile& q : t.metadata.qos) {
      qos.push_back({{"reliability", ToString(q.reliability)},
                     {"durability", ToString(q.durability)},
                     {"history", ToString(q.history)},
                     {"depth", q.depth}});
    }
    topics.push_back({{"name", t.metadata.name},
                      {"type", t.metadata.type},
                      {"serialization_format", t.metadata.serialization_format},
                      {"count", t.message_count},
                      {"qos", qos},
                      {"qos_summary", QosColumn(t.metadata.qos)}});
  }
  nlohmann::json files = nlohmann::json::array();
  for (const std::string& f : r.files()) {
    std::error_code ec;
    const auto bytes = fs::file_size(f, ec);
    files.push_back({{"path", f}, {"bytes", ec ? 0 : bytes}});
  }
  const nlohmann::json out = {{"path", r.path()},
                              {"format", "rosbag2"},
                              {"storage", r.storage_identifier()},
                              {"mcap_profile", r.mcap_profile()},
                              {"metadata_version", r.metadata_version()},
                              {"files", files},
                              {"messages", r.message_count()},
                              {"start_ns", r.start_ns()},
                              {"end_ns", r.end_ns()},
                              {"duration_s", static_cast<double>(r.duration_ns()) * 1e-9},
                              {"topics", topics}};
  return out.dump(2) + "\n";
}

void PrintRosbag2Info(const std::string& path, bool json, std::ostream& out) {
  const Rosbag2Reader reader(path);
  out << (json ? Rosbag2InfoJson(reader) : Rosbag2InfoText(reader));
}

}  // namespace tevir::bag::rosbag2
