#pragma once

// The MCAP container (https://mcap.dev/spec, major version 0): a reader that checks what the
// format lets it check (magic at both ends, record bounds, chunk sizes and CRCs, the data and
// summary section CRCs, the summary and indexes against the data), and a writer of chunked,
// indexed files with the ros2 profile's conventions. docs/rosbag2.md.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "clients/bag/rosbag2/crc32.h"

namespace tevir::bag::rosbag2 {

/// Chunk compression: none (""), LZ4 frame ("lz4") or Zstandard ("zstd").
enum class McapCompression { kNone, kLz4, kZstd };

/// The compression field's value: "", "lz4" or "zstd".
const char* ToString(McapCompression c);

/// A Schema record. ros2 profile: name is the message type, encoding "ros2msg" or "ros2idl".
struct McapSchema {
  uint16_t id = 0;
  std::string name;
  std::string encoding;
  std::vector<uint8_t> data;
};

/// A Channel record. ros2 profile: topic is the ROS name, message_encoding "cdr", metadata
/// `offered_qos_profiles` (and `topic_type_hash`).
struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  ///< 0: no schema
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
};

/// A Message record. Times are ns (rosbag2: since the Unix epoch; log_time is the receive time).
struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  uint64_t publish_time = 0;
  std::vector<uint8_t> data;
};

/// A Metadata record (rosbag2 writes one named "rosbag2").
struct McapMetadata {
  std::string name;
  std::map<std::string, std::string> metadata;
};

/// What a Statistics record says (or a scan counted).
struct McapStatistics {
  uint64_t message_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0;  ///< 0 when there are no messages
  uint64_t message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

/// A Chunk Index record (summary section): where a chunk and its message indexes are.
struct McapChunkIndex {
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  uint64_t chunk_start_offset = 0;  ///< of the Chunk record from the start of the file
  uint64_t chunk_length = 0;        ///< of the whole record, opcode and length included
  std::map<uint16_t, uint64_t> message_index_offsets;  ///< channel -> Message Index record
  uint64_t message_index_length = 0;  ///< all Message Index records after the chunk
  std::string compression;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

/// One Chunk record of the data section, as a scan found it.
struct McapChunkInfo {
  uint64_t offset = 0;  ///< of the record (its opcode) from the start of the file
  std::string compression;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;  ///< 0: not computed by the writer
  uint64_t message_count = 0;
};

/// Reads an MCAP file. The constructor checks the magic at both ends, the Header (first record;
/// any profile, reported by profile()), the Footer and, when there is one, the summary section
/// (its CRC when non-zero). With a summary holding Statistics, schemas, channels, counts and
/// metadata come from it and the data section is scanned only when messages are first read;
/// otherwise the constructor scans. The scan reads every record in bounds, decompresses each
/// chunk checking its size and CRC, checks the data section CRC of the Data End record when
/// non-zero, and checks the summary (statistics, chunk and message indexes) against the data.
/// Unknown records are skipped by their length. Every failure is a BagError naming the file and
/// the byte offset. Not thread-safe (reading caches decompressed chunks).
class McapReader {
 public:
  /// Iterates messages in log_time order (file order among equal times). Must not outlive
  /// its reader.
  class Cursor {
   public:
    /// Reads the next message into `*out`; false at the end. Throws BagError.
    bool Next(McapMessage* out);

   private:
    friend class McapReader;
    Cursor(McapReader* reader, std::vector<bool> channels);
    McapReader* reader_;
    std::vector<bool> channels_;  ///< by channel id; empty: all
    size_t next_ = 0;
  };

  /// Opens `path` (see the class comment); throws BagError.
  explicit McapReader(const std::string& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  const std::string& path() const { return path_; }
  /// The Header's profile ("ros2" for rosbag2 files) and library.
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }
  /// Whether the file has a summary section with a Statistics record.
  bool has_summary() const { return has_statistics_; }
  const std::map<uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<uint16_t, McapChannel>& channels() const { return channels_; }
  const std::vector<McapMetadata>& metadata() const { return metadata_; }
  /// From the Statistics record, or counted by the scan.
  const McapStatistics& statistics() const { return statistics_; }

  /// Scans the data section once (see the class comment); later calls do nothing.
  void Scan();
  /// The data section's chunks (scans first).
  const std::vector<McapChunkInfo>& Chunks();
  /// A cursor over the messages of these channel ids (all if empty); scans first.
  Cursor Messages(const std::vector<uint16_t>& channel_ids);
  /// Calls `fn` for each message of these channels (all if empty) in log_time order (file
  /// order among equal times); stops when fn returns false. Throws BagError.
  void ForEach(const std::vector<uint16_t>& channel_ids,
               const std::function<bool(const McapMessage&)>& fn);

 private:
  struct IndexEntry;
  struct Summary;
  struct ScanState;
  class Source;
  void Open();
  void ReadAt(uint64_t offset, void* data, size_t size);
  void ReadSummary(uint64_t summary_start, uint64_t summary_offset_start, uint32_t summary_crc);
  void ReadMetadataByIndex();
  void ScanRecord(Source& source, ScanState& state, uint8_t opcode, uint64_t offset,
                  uint64_t length);
  void ScanChunk(Source& source, ScanState& state, uint64_t offset, uint64_t length);
  void FinishMessageIndexRun(ScanState& state);
  void VerifyAgainstSummary(const ScanState& state);
  const std::vector<uint8_t>& ChunkData(size_t chunk);
  void ReadMessage(const IndexEntry& e, McapMessage* out);
  std::string Where(uint64_t offset) const;

  std::string path_;
  std::FILE* file_ = nullptr;
  uint64_t file_position_ = 0;  ///< where the FILE is, to seek only when needed
  uint64_t file_size_ = 0;
  uint64_t footer_offset_ = 0;
  std::string profile_;
  std::string library_;
  bool has_statistics_ = false;
  bool scanned_ = false;
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  std::vector<McapMetadata> metadata_;
  McapStatistics statistics_;
  std::vector<McapChunkInfo> chunks_;
  std::vector<uint64_t> chunk_payload_offsets_;  ///< file offset of each chunk's records field
  std::vector<IndexEntry> index_;                ///< sorted by log_time after the scan
  std::unique_ptr<Summary> summary_;             ///< what the summary section claims
  std::list<std::pair<size_t, std::vector<uint8_t>>> chunk_cache_;  ///< most recent first
};

/// Options of McapWriter.
struct McapWriterOptions {
  McapCompression compression = McapCompression::kZstd;
  /// A chunk is closed when its uncompressed records reach this many bytes.
  size_t chunk_size = 1 << 20;
  std::string profile = "ros2";
  std::string library = "tevir";
};

/// Writes a new MCAP file: magic, Header; Schema, Channel and Message records inside Chunks
/// (compressed as chosen, with CRCs) each followed by its Message Index records; Metadata records;
/// Data End with the data section CRC; a summary section (schemas, channels, statistics,
/// metadata indexes, chunk indexes) with Summary Offsets; Footer with the summary CRC; magic.
/// Not thread-safe.
class McapWriter {
 public:
  /// Creates `path`; refuses an existing file. Throws BagError.
  explicit McapWriter(const std::string& path, const McapWriterOptions& options = {});
  /// Closes (see Close()); errors there are lost, so call Close() to see them.
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Adds a schema; returns its id (from 1).
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Adds a channel on a schema added before (or 0); returns its id (from 1).
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata);
  /// Appends a message on a channel added before. Times in ns.
  void Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time, uint64_t publish_time,
             const uint8_t* data, size_t size);
  /// Writes a Metadata record.
  void AddMetadata(const std::string& name, const std::map<std::string, std::string>& metadata);
  /// Writes the last chunk, Data End, the summary, Footer and magic, and closes the file.
  /// Idempotent. Throws BagError.
  void Close();

 private:
  void FlushChunk();
  void Put(const void* data, size_t size);
  void PutRecord(uint8_t opcode, const std::vector<uint8_t>& content);
  void CheckOpen() const;

  std::string path_;
  McapWriterOptions options_;
  std::FILE* file_ = nullptr;
  uint64_t position_ = 0;
  Crc32 data_crc_;     ///< of the data section so far (magic included)
  Crc32 summary_crc_;  ///< of the summary and summary offset sections
  enum class Section { kData, kSummary, kEnd } section_ = Section::kData;
  bool closing_ = false;
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  struct MetadataIndex {
    uint64_t offset;
    uint64_t length;
    std::string name;
  };
  std::vector<MetadataIndex> metadata_index_;
  McapStatistics statistics_;
  uint32_t metadata_count_ = 0;
  // The open chunk: its records, its time range and each channel's (log_time, offset) pairs.
  std::vector<uint8_t> chunk_;
  bool chunk_has_messages_ = false;
  uint64_t chunk_start_ = 0;
  uint64_t chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_message_index_;
  std::vector<McapChunkIndex> chunk_indexes_;
};

}  // namespace tevir::bag::rosbag2
