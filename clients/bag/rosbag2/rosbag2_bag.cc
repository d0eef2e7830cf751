#include "clients/bag/rosbag2/rosbag2_bag.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <tuple>

#include "clients/bag/bag_file.h"

namespace tevir::bag::rosbag2 {
namespace {

namespace fs = std::filesystem;

enum class FileKind { kOther, kSqlite3, kMcap };

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// What a file is by its first bytes.
FileKind Sniff(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BagError("cannot open '" + path + "'");
  char head[16] = {};
  in.read(head, sizeof(head));
  const auto n = static_cast<size_t>(in.gcount());
  if (n >= 16 && std::memcmp(head, "SQLite format 3", 16) == 0) return FileKind::kSqlite3;
  static const char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  if (n >= 8 && std::memcmp(head, kMcapMagic, 8) == 0) return FileKind::kMcap;
  return FileKind::kOther;
}

// What a storage file is: by its extension, as rosbag2 decides, else by its first bytes.
FileKind KindOf(const std::string& path) {
  if (EndsWith(path, ".db3")) return FileKind::kSqlite3;
  if (EndsWith(path, ".mcap")) return FileKind::kMcap;
  return Sniff(path);
}

const char* StorageName(FileKind k) { return k == FileKind::kMcap ? "mcap" : "sqlite3"; }

// A file named in relative_file_paths: relative to the bag folder; bags of early distros name
// it relative to the folder's parent ("bag/bag_0.db3").
std::string Resolve(const fs::path& dir, const std::string& relative) {
  const fs::path candidates[] = {dir / relative, dir.parent_path() / relative,
                                 dir / fs::path(relative).filename()};
  std::error_code ec;
  for (const fs::path& p : candidates) {
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  throw BagError("'" + dir.string() + "': metadata.yaml lists '" + relative +
                 "', which is not in the folder");
}

std::vector<QosProfile> ParseStorageQos(const std::string& yaml, const std::string& file,
                                        const std::string& topic) {
  try {
    return ParseQosProfiles(yaml);
  } catch (const BagError& e) {
    throw BagError("'" + file + "': topic " + topic + ": " + e.what());
  }
}

std::string DefaultDistro(int version) {
  if (version >= 9) return "jazzy";
  if (version >= 7) return "iron";
  return "humble";
}

}  // namespace

bool IsRosbag2Path(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return true;
  if (!fs::exists(path, ec)) throw BagError("no file or folder '" + path + "'");
  switch (Sniff(path)) {
    case FileKind::kMcap:
      return true;
    case FileKind::kSqlite3:
      return SqliteRosDistro(path) != kDistro;
    case FileKind::kOther:
      return false;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Reader

struct Rosbag2Reader::File {
  std::string path;
  FileKind kind = FileKind::kOther;
  std::unique_ptr<Sqlite3Reader> sqlite;
  std::unique_ptr<McapReader> mcap;
  std::map<int64_t, size_t> topic_of;  ///< sqlite3 topic id or MCAP channel id -> topic index
};

Rosbag2Reader::Rosbag2Reader(const std::string& path) : path_(path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    const fs::path dir(path);
    const fs::path meta = dir / "metadata.yaml";
    if (fs::exists(meta, ec)) {
      metadata_ = ReadMetadataFile(meta.string());
      has_metadata_file_ = true;
      if (!metadata_.compression_mode.empty() || !metadata_.compression_format.empty()) {
        throw BagError("'" + path + "' is compressed (compression_mode '" +
                       metadata_.compression_mode + "', compression_format '" +
                       metadata_.compression_format +
                       "'); this reader takes uncompressed bags (decompress with ros2 bag "
                       "convert)");
      }
      if (metadata_.storage_identifier != "sqlite3" && metadata_.storage_identifier != "mcap") {
        throw BagError("'" + meta.string() + "': storage_identifier '" +
                       metadata_.storage_identifier + "' (this reader takes sqlite3 and mcap)");
      }
      if (metadata_.relative_file_paths.empty()) {
        throw BagError("'" + meta.string() + "' lists no storage file");
      }
      for (const std::string& p : metadata_.relative_file_paths) files_.push_back(Resolve(dir, p));
    } else {
      // No metadata.yaml (a recording that did not finish): the folder's one storage file.
      std::vector<std::string> found;
      for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string p = entry.path().string();
        if (entry.is_regular_file() && (EndsWith(p, ".db3") || EndsWith(p, ".mcap"))) {
          found.push_back(p);
        }
      }
      if (ec) throw BagError("cannot list '" + path + "': " + ec.message());
      std::sort(found.begin(), found.end());
      if (found.size() != 1) {
        throw BagError("'" + path + "' has no metadata.yaml and " + std::to_string(found.size()) +
                       " .db3/.mcap files (it takes exactly one; ros2 bag reindex writes the "
                       "metadata of several)");
      }
      files_ = found;
    }
  } else if (fs::is_regular_file(path, ec)) {
    files_ = {path};
  } else {
    throw BagError("no file or folder '" + path + "'");
  }

  for (const std::string& f : files_) OpenFile(f);
  if (has_metadata_file_) {
    for (const TopicInformation& t : metadata_.topics) {
      topics_.push_back(Rosbag2Topic{t.topic, t.message_count, {}});
    }
  }
  for (auto& file : open_files_) AddStorageTopics(*file);
  if (!has_metadata_file_) DeriveMetadata();
}

Rosbag2Reader::~Rosbag2Reader() = default;

void Rosbag2Reader::OpenFile(const std::string& path) {
  auto file = std::make_unique<File>();
  file->path = path;
  file->kind = KindOf(path);
  if (has_metadata_file_ && file->kind != FileKind::kOther &&
      metadata_.storage_identifier != StorageName(file->kind)) {
    throw BagError("'" + path + "' is a " + StorageName(file->kind) + " file, metadata.yaml says " +
                   metadata_.storage_identifier);
  }
  switch (file->kind) {
    case FileKind::kSqlite3:
      file->sqlite = std::make_unique<Sqlite3Reader>(path);
      break;
    case FileKind::kMcap:
      file->mcap = std::make_unique<McapReader>(path);
      if (mcap_profile_.empty()) mcap_profile_ = file->mcap->profile();
      break;
    case FileKind::kOther:
      throw BagError("'" + path + "' is neither a sqlite3 (.db3) nor an MCAP (.mcap) file");
  }
  open_files_.push_back(std::move(file));
}

int Rosbag2Reader::TopicIndex(const std::string& name) const {
  for (size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i].metadata.name == name) return static_cast<int>(i);
  }
  return -1;
}

void Rosbag2Reader::AddStorageTopics(File& file) {
  // Adds (or finds) one storage topic; counts come from the storage (summed over the files) for
  // topics that metadata.yaml does not list, which are after those it lists.
  const size_t listed = has_metadata_file_ ? metadata_.topics.size() : 0;
  const auto add = [&](int64_t storage_id, TopicMetadata t, MessageDefinition definition,
                       uint64_t count) {
    int index = TopicIndex(t.name);
    if (index < 0) {
      topics_.push_back(Rosbag2Topic{std::move(t), count, {}});
      index = static_cast<int>(topics_.size() - 1);
    } else {
      Rosbag2Topic& known = topics_[static_cast<size_t>(index)];
      if (known.metadata.type != t.type) {
        throw BagError("'" + file.path + "': topic " + t.name + " is of type " + t.type +
                       ", metadata.yaml says " + known.metadata.type);
      }
      if (static_cast<size_t>(index) >= listed) known.message_count += count;
    }
    Rosbag2Topic& topic = topics_[static_cast<size_t>(index)];
    if (topic.definition.text.empty() && !definition.text.empty()) {
      topic.definition = std::move(definition);
    }
    file.topic_of[storage_id] = static_cast<size_t>(index);
  };

  if (file.sqlite != nullptr) {
    const std::map<int64_t, uint64_t> counts = file.sqlite->MessageCounts();
    for (const Sqlite3Topic& s : file.sqlite->topics()) {
      TopicMetadata t{s.name, s.type, s.serialization_format,
                      ParseStorageQos(s.offered_qos_profiles, file.path, s.name),
                      s.type_description_hash};
      MessageDefinition definition;
      for (const Sqlite3MessageDefinition& d : file.sqlite->message_definitions()) {
        if (d.topic_type == s.type) definition = {d.encoding, d.encoded_message_definition};
      }
      const auto c = counts.find(s.id);
      add(s.id, std::move(t), std::move(definition), c == counts.end() ? 0 : c->second);
    }
  } else {
    const McapStatistics& stats = file.mcap->statistics();
    for (const auto& [id, channel] : file.mcap->channels()) {
      TopicMetadata t;
      t.name = channel.topic;
      t.serialization_format = channel.message_encoding;
      MessageDefinition definition;
      const auto schema = file.mcap->schemas().find(channel.schema_id);
      if (channel.schema_id != 0 && schema != file.mcap->schemas().end()) {
        t.type = schema->second.name;
        definition = {schema->second.encoding,
                      std::string(schema->second.data.begin(), schema->second.data.end())};
      }
      const auto qos = channel.metadata.find("offered_qos_profiles");
      if (qos != channel.metadata.end()) t.qos = ParseStorageQos(qos->second, file.path, t.name);
      const auto hash = channel.metadata.find("topic_type_hash");
      if (hash != channel.metadata.end()) t.type_description_hash = hash->second;
      const auto c = stats.channel_message_counts.find(id);
      add(id, std::move(t), std::move(definition),
          c == stats.channel_message_counts.end() ? 0 : c->second);
    }
  }
}

void Rosbag2Reader::DeriveMetadata() {
  File& file = *open_files_.front();
  metadata_ = BagMetadata{};
  metadata_.version = 0;
  metadata_.storage_identifier = StorageName(file.kind);
  int64_t first = 0;
  int64_t last = 0;
  if (file.sqlite != nullptr) {
    std::tie(first, last) = file.sqlite->TimeRange();
  } else if (file.mcap->statistics().message_count > 0) {
    first = static_cast<int64_t>(file.mcap->statistics().message_start_time);
    last = static_cast<int64_t>(file.mcap->statistics().message_end_time);
  }
  for (const Rosbag2Topic& t : topics_) {
    metadata_.topics.push_back(TopicInformation{t.metadata, t.message_count});
    metadata_.message_count += t.message_count;
  }
  metadata_.starting_time_ns = first;
  metadata_.duration_ns = last - first;
  const std::string name = fs::path(file.path).filename().string();
  metadata_.relative_file_paths = {name};
  metadata_.files = {FileInformation{name, first, last - first, metadata_.message_count}};
}

void Rosbag2Reader::ForEach(const std::vector<std::string>& topic_names, const MessageFn& fn) {
  std::vector<bool> wanted(topics_.size(), topic_names.empty());
  for (const std::string& name : topic_names) {
    const int index = TopicIndex(name);
    if (index < 0) {
      std::string have;
      for (const Rosbag2Topic& t : topics_) have += (have.empty() ? "" : ", ") + t.metadata.name;
      throw BagError("'" + path_ + "' has no topic '" + name + "' (it has " +
                     (have.empty() ? "none" : have) + ")");
    }
    wanted[static_cast<size_t>(index)] = true;
  }

  // One cursor per file holding a wanted topic, each with its next message.
  struct Head {
    File* file = nullptr;
    std::optional<Sqlite3Reader::Cursor> sqlite;
    std::optional<McapReader::Cursor> mcap;
    Sqlite3Message sqlite_message;
    McapMessage mcap_message;
    bool valid = false;
    int64_t timestamp_ns = 0;
    size_t topic = 0;
    const std::vector<uint8_t>* data = nullptr;
  };
  const auto advance = [](Head& h) {
    int64_t id = 0;
    if (h.sqlite) {
      h.valid = h.sqlite->Next(&h.sqlite_message);
      id = h.sqlite_message.topic_id;
      h.timestamp_ns = h.sqlite_message.timestamp_ns;
      h.data = &h.sqlite_message.data;
    } else {
      h.valid = h.mcap->Next(&h.mcap_message);
      id = h.mcap_message.channel_id;
      if (h.valid &&
          h.mcap_message.log_time > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
        throw BagError("'" + h.file->path + "': a message at log_time " +
                       std::to_string(h.mcap_message.log_time) + " ns, beyond int64");
      }
      h.timestamp_ns = static_cast<int64_t>(h.mcap_message.log_time);
      h.data = &h.mcap_message.data;
    }
    if (!h.valid) return;
    const auto it = h.file->topic_of.find(id);
    if (it == h.file->topic_of.end()) {
      throw BagError("'" + h.file->path + "': a message on topic id " + std::to_string(id) +
                     ", which the file's topics lack");
    }
    h.topic = it->second;
  };
  std::vector<std::unique_ptr<Head>> heads;
  for (auto& file : open_files_) {
    std::vector<int64_t> ids;
    if (!topic_names.empty()) {
      for (const auto& [id, topic] : file->topic_of) {
        if (wanted[topic]) ids.push_back(id);
      }
      if (ids.empty()) continue;
    }
    auto h = std::make_unique<Head>();
    h->file = file.get();
    if (file->sqlite != nullptr) {
      h->sqlite.emplace(file->sqlite->Messages(ids));
    } else {
      h->mcap.emplace(file->mcap->Messages(std::vector<uint16_t>(ids.begin(), ids.end())));
    }
    advance(*h);
    heads.push_back(std::move(h));
  }

  // Merge by receive time; ties go to the earlier file.
  for (;;) {
    Head* best = nullptr;
    for (auto& h : heads) {
      if (h->valid && (best == nullptr || h->timestamp_ns < best->timestamp_ns)) best = h.get();
    }
    if (best == nullptr) return;
    if (!fn(best->topic, best->timestamp_ns, *best->data)) return;
    advance(*best);
  }
}

// ---------------------------------------------------------------------------------------------
// Writer

Rosbag2Writer::Rosbag2Writer(const std::string& folder, const Rosbag2WriterOptions& options)
    : folder_(folder), options_(options) {
  const bool mcap = options.storage_identifier == "mcap";
  if (!mcap && options.storage_identifier != "sqlite3") {
    throw BagError("Rosbag2Writer: storage '" + options.storage_identifier +
                   "' (it writes sqlite3 and mcap)");
  }
  metadata_.version = options.metadata_version != 0 ? options.metadata_version : (mcap ? 9 : 5);
  if (metadata_.version < kMinMetadataVersion || metadata_.version > kMaxMetadataVersion) {
    throw BagError("Rosbag2Writer: metadata version " + std::to_string(metadata_.version) +
                   " (it writes " + std::to_string(kMinMetadataVersion) + " to " +
                   std::to_string(kMaxMetadataVersion) + ")");
  }
  metadata_.ros_distro =
      options.ros_distro.empty() ? DefaultDistro(metadata_.version) : options.ros_distro;
  metadata_.storage_identifier = options.storage_identifier;

  std::error_code ec;
  if (fs::exists(folder, ec)) throw BagError("'" + folder + "' exists; not overwriting it");
  fs::create_directories(folder, ec);
  if (ec) throw BagError("cannot create '" + folder + "': " + ec.message());
  // Files are named after the folder, as rosbag2 names them.
  fs::path base = fs::path(folder).lexically_normal();
  if (base.filename().empty()) base = base.parent_path();
  std::string name = base.filename().string();
  if (name.empty() || name == "." || name == "..") name = "rosbag2";
  const std::string file = name + "_0." + (mcap ? "mcap" : "db3");
  file_path_ = (fs::path(folder) / file).string();
  metadata_.relative_file_paths = {file};
  if (mcap) {
    McapWriterOptions o;
    o.compression = options.mcap_compression;
    o.chunk_size = options.mcap_chunk_size;
    mcap_ = std::make_unique<McapWriter>(file_path_, o);
  } else {
    sqlite_ = std::make_unique<Sqlite3Writer>(file_path_, metadata_.ros_distro);
  }
}

Rosbag2Writer::~Rosbag2Writer() {
  try {
    Close();
  } catch (const BagError&) {
    // Nothing more can be saved: the storage file keeps what was written, metadata.yaml is
    // missing and readers fall back to the storage alone.
  }
}

size_t Rosbag2Writer::AddTopic(const TopicMetadata& topic, const MessageDefinition& definition) {
  if (closed_) throw BagError("'" + folder_ + "' is closed");
  for (const TopicInformation& t : metadata_.topics) {
    if (t.topic.name == topic.name) {
      throw BagError("'" + folder_ + "': topic " + topic.name + " added twice");
    }
  }
  TopicMetadata t = topic;
  if (t.serialization_format.empty()) t.serialization_format = "cdr";
  const std::string qos = QosProfilesYaml(t.qos, metadata_.version);
  if (sqlite_ != nullptr) {
    storage_ids_.push_back(
        sqlite_->AddTopic(Sqlite3Topic{0, t.name, t.type, t.serialization_format, qos, ""}));
  } else {
    // One schema per type, one channel per topic.
    uint16_t schema = 0;
    for (size_t i = 0; i < schema_types_.size(); ++i) {
      if (schema_types_[i] == t.type) schema = schema_ids_[i];
    }
    if (schema == 0) {
      schema = mcap_->AddSchema(
          t.type, definition.encoding.empty() ? "ros2msg" : definition.encoding, definition.text);
      schema_types_.push_back(t.type);
      schema_ids_.push_back(schema);
    }
    storage_ids_.push_back(mcap_->AddChannel(
        schema, t.name, t.serialization_format,
        {{"offered_qos_profiles", qos}, {"topic_type_hash", t.type_description_hash}}));
  }
  sequences_.push_back(0);
  metadata_.topics.push_back(TopicInformation{std::move(t), 0});
  return metadata_.topics.size() - 1;
}

void Rosbag2Writer::Write(size_t topic, int64_t timestamp_ns, const uint8_t* data, size_t size) {
  if (closed_) throw BagError("'" + folder_ + "' is closed");
  if (topic >= metadata_.topics.size()) {
    throw BagError("'" + folder_ + "': no topic " + std::to_string(topic) + " (" +
                   std::to_string(metadata_.topics.size()) + " added)");
  }
  if (timestamp_ns < 0) {
    throw BagError("'" + folder_ + "': negative timestamp " + std::to_string(timestamp_ns));
  }
  if (sqlite_ != nullptr) {
    sqlite_->Write(storage_ids_[topic], timestamp_ns, data, size);
  } else {
    const auto t = static_cast<uint64_t>(timestamp_ns);
    mcap_->Write(static_cast<uint16_t>(storage_ids_[topic]), ++sequences_[topic], t, t, data, size);
  }
  first_ns_ = metadata_.message_count == 0 ? timestamp_ns : std::min(first_ns_, timestamp_ns);
  last_ns_ = metadata_.message_count == 0 ? timestamp_ns : std::max(last_ns_, timestamp_ns);
  ++metadata_.message_count;
  ++metadata_.topics[topic].message_count;
}

void Rosbag2Writer::Close() {
  if (closed_) return;
  closed_ = true;
  metadata_.starting_time_ns = first_ns_;
  metadata_.duration_ns = last_ns_ - first_ns_;
  metadata_.files = {FileInformation{metadata_.relative_file_paths.front(), first_ns_,
                                     last_ns_ - first_ns_, metadata_.message_count}};
  const std::string body = MetadataBodyYaml(metadata_);
  if (sqlite_ != nullptr) {
    sqlite_->SetMetadata(metadata_.version, body);
    sqlite_->Close();
  } else {
    mcap_->AddMetadata("rosbag2",
                       {{"ROS_DISTRO", metadata_.ros_distro}, {"serialized_metadata", body}});
    mcap_->Close();
  }
  WriteMetadataFile((fs::path(folder_) / "metadata.yaml").string(), metadata_);
}

}  // namespace tevir::bag::rosbag2
