#include "clients/bag/rosbag2/mcap.h"

#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>
#include <tuple>

#include "clients/bag/bag_file.h"

namespace tevir::bag::rosbag2 {
namespace {

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

enum Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

constexpr uint64_t kRecordHeader = 9;  // opcode + u64 content length
constexpr uint64_t kFooterRecord = kRecordHeader + 20;
constexpr uint64_t kMessageFields = 2 + 4 + 8 + 8;      // before a Message's data
constexpr uint64_t kMaxChunkBytes = uint64_t{1} << 32;  // refused beyond (4 GiB)
constexpr size_t kChunkCacheSize = 4;

std::string OpcodeName(uint8_t op) {
  static const char* const kNames[] = {"",           "Header",           "Footer",
                                       "Schema",     "Channel",          "Message",
                                       "Chunk",      "Message Index",    "Chunk Index",
                                       "Attachment", "Attachment Index", "Statistics",
                                       "Metadata",   "Metadata Index",   "Summary Offset",
                                       "Data End"};
  if (op >= 0x01 && op <= 0x0F) return kNames[op];
  char buf[16];
  std::snprintf(buf, sizeof(buf), "opcode 0x%02X", op);
  return buf;
}

std::string Hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08X", v);
  return buf;
}

uint16_t Le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | p[1] << 8); }
uint32_t Le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}
uint64_t Le64(const uint8_t* p) { return Le32(p) | static_cast<uint64_t>(Le32(p + 4)) << 32; }

// Where a record is, for error messages: "'f.mcap': Channel record at offset 120" (in the
// chunk at offset 64, for records inside a chunk).
struct Place {
  const std::string* path;
  uint64_t offset;
  const char* kind;
  bool in_chunk = false;
  uint64_t chunk_offset = 0;

  std::string Describe() const {
    std::string s = "'" + *path + "': " + kind + " at offset " + std::to_string(offset);
    if (in_chunk) s += " of the chunk at offset " + std::to_string(chunk_offset);
    return s;
  }
};

// Bounds-checked little-endian fields of one record's content.
class Fields {
 public:
  Fields(const uint8_t* data, uint64_t size, const Place& place)
      : p_(data), n_(size), place_(place) {}

  uint8_t U8(const char* field) {
    Need(1, field);
    return p_[pos_++];
  }
  uint16_t U16(const char* field) {
    Need(2, field);
    pos_ += 2;
    return Le16(p_ + pos_ - 2);
  }
  uint32_t U32(const char* field) {
    Need(4, field);
    pos_ += 4;
    return Le32(p_ + pos_ - 4);
  }
  uint64_t U64(const char* field) {
    Need(8, field);
    pos_ += 8;
    return Le64(p_ + pos_ - 8);
  }
  std::string String(const char* field) {
    const uint32_t len = U32(field);
    Need(len, field);
    pos_ += len;
    return std::string(reinterpret_cast<const char*>(p_ + pos_ - len), len);
  }
  std::vector<uint8_t> Bytes32(const char* field) {
    const uint32_t len = U32(field);
    Need(len, field);
    pos_ += len;
    return std::vector<uint8_t>(p_ + pos_ - len, p_ + pos_);
  }
  // A u32 byte length, then that many bytes read by a nested Fields.
  Fields Sub(const char* field) {
    const uint32_t len = U32(field);
    Need(len, field);
    pos_ += len;
    return Fields(p_ + pos_ - len, len, place_);
  }
  std::map<std::string, std::string> StringMap(const char* field) {
    Fields f = Sub(field);
    std::map<std::string, std::string> out;
    while (f.remaining() > 0) {
      std::string key = f.String(field);
      out[key] = f.String(field);
    }
    return out;
  }
  std::map<uint16_t, uint64_t> CountMap(const char* field) {
    Fields f = Sub(field);
    std::map<uint16_t, uint64_t> out;
    while (f.remaining() > 0) {
      const uint16_t key = f.U16(field);
      out[key] = f.U64(field);
    }
    return out;
  }
  uint64_t remaining() const { return n_ - pos_; }
  const uint8_t* here() const { return p_ + pos_; }
  void Skip(uint64_t n, const char* field) {
    Need(n, field);
    pos_ += n;
  }

 private:
  void Need(uint64_t k, const char* field) const {
    if (k > n_ - pos_) {
      throw BagError(place_.Describe() + ": field '" + field + "' runs past the end of the record");
    }
  }
  const uint8_t* p_;
  uint64_t n_;
  uint64_t pos_ = 0;
  Place place_;
};

McapSchema ParseSchema(Fields f) {
  McapSchema s;
  s.id = f.U16("id");
  s.name = f.String("name");
  s.encoding = f.String("encoding");
  s.data = f.Bytes32("data");
  return s;
}

McapChannel ParseChannel(Fields f) {
  McapChannel c;
  c.id = f.U16("id");
  c.schema_id = f.U16("schema_id");
  c.topic = f.String("topic");
  c.message_encoding = f.String("message_encoding");
  c.metadata = f.StringMap("metadata");
  return c;
}

McapMetadata ParseMetadataRecord(Fields f) {
  McapMetadata m;
  m.name = f.String("name");
  m.metadata = f.StringMap("metadata");
  return m;
}

bool Same(const McapSchema& a, const McapSchema& b) {
  return a.id == b.id && a.name == b.name && a.encoding == b.encoding && a.data == b.data;
}

bool Same(const McapChannel& a, const McapChannel& b) {
  return a.id == b.id && a.schema_id == b.schema_id && a.topic == b.topic &&
         a.message_encoding == b.message_encoding && a.metadata == b.metadata;
}

// Decodes a chunk's records field into `size` bytes; the one place the compression libraries'
// errors become BagError.
std::vector<uint8_t> Decompress(const std::string& compression, const uint8_t* src, uint64_t n,
                                uint64_t size, const Place& place) {
  const std::string where = place.Describe();
  // uncompressed_size comes from the file, and is checked before anything is allocated (a
  // fuzzed file asked for 4 GiB): an uncompressed chunk is its own size, a compressed one at
  // most kMaxDecompressedChunk and kMaxChunkRatio times its compressed size (rosbag2 writes chunks
  // of about 1 MiB; camera data compresses far less than 4096:1).
  constexpr uint64_t kMaxDecompressedChunk = 256ull << 20;
  constexpr uint64_t kMaxChunkRatio = 4096;
  if (compression.empty()) {
    if (n != size) {
      throw BagError(where + ": an uncompressed chunk of " + std::to_string(n) +
                     " bytes says uncompressed_size " + std::to_string(size));
    }
  } else if (size > kMaxDecompressedChunk || size > n * kMaxChunkRatio + 65536) {
    throw BagError(where + ": a " + compression + " chunk of " + std::to_string(n) +
                   " bytes says uncompressed_size " + std::to_string(size) +
                   ", beyond tevir's limit (256 MiB, and 4096 times the compressed size)");
  }
  std::vector<uint8_t> out(size);
  if (compression.empty()) {
    if (n > 0) std::memcpy(out.data(), src, n);
  } else if (compression == "zstd") {
    uint8_t dummy = 0;
    const size_t r = ZSTD_decompress(size > 0 ? out.data() : &dummy, size, src, n);
    if (ZSTD_isError(r) != 0) {
      throw BagError(where + ": zstd cannot decompress the chunk: " + ZSTD_getErrorName(r));
    }
    if (r != size) {
      throw BagError(where + ": the chunk decompresses to " + std::to_string(r) +
                     " bytes, uncompressed_size says " + std::to_string(size));
    }
  } else if (compression == "lz4") {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)) != 0) {
      throw BagError(where + ": cannot create an LZ4 decompression context");
    }
    const std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(
        raw, &LZ4F_freeDecompressionContext);
    uint8_t dummy = 0;
    uint8_t* dst = size > 0 ? out.data() : &dummy;
    uint64_t in_pos = 0;
    uint64_t out_pos = 0;
    size_t hint = 1;
    // One or more frames, until the input is used up.
    while (in_pos < n) {
      size_t dst_avail = static_cast<size_t>(size - out_pos);
      size_t src_avail = static_cast<size_t>(n - in_pos);
      hint =
          LZ4F_decompress(ctx.get(), dst + out_pos, &dst_avail, src + in_pos, &src_avail, nullptr);
      if (LZ4F_isError(hint) != 0) {
        throw BagError(where + ": LZ4 cannot decompress the chunk: " + LZ4F_getErrorName(hint));
      }
      in_pos += src_avail;
      out_pos += dst_avail;
      if (src_avail == 0 && dst_avail == 0) {
        throw BagError(where + ": the chunk decompresses to more than its uncompressed_size " +
                       std::to_string(size));
      }
    }
    if (hint != 0) throw BagError(where + ": the LZ4 frame of the chunk is cut short");
    if (out_pos != size) {
      throw BagError(where + ": the chunk decompresses to " + std::to_string(out_pos) +
                     " bytes, uncompressed_size says " + std::to_string(size));
    }
  } else {
    throw BagError(where + ": unknown chunk compression '" + compression +
                   "' (this reader takes '', 'lz4' and 'zstd')");
  }
  return out;
}

std::vector<uint8_t> Compress(McapCompression c, const std::vector<uint8_t>& in,
                              const std::string& path) {
  std::vector<uint8_t> out;
  switch (c) {
    case McapCompression::kNone:
      return in;
    case McapCompression::kZstd: {
      out.resize(ZSTD_compressBound(in.size()));
      const size_t r = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
      if (ZSTD_isError(r) != 0) {
        throw BagError("'" + path + "': zstd cannot compress a chunk: " + ZSTD_getErrorName(r));
      }
      out.resize(r);
      return out;
    }
    case McapCompression::kLz4: {
      LZ4F_preferences_t prefs;
      std::memset(&prefs, 0, sizeof(prefs));
      prefs.frameInfo.contentSize = in.size();
      out.resize(LZ4F_compressFrameBound(in.size(), &prefs));
      const size_t r = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
      if (LZ4F_isError(r) != 0) {
        throw BagError("'" + path + "': LZ4 cannot compress a chunk: " + LZ4F_getErrorName(r));
      }
      out.resize(r);
      return out;
    }
  }
  return out;
}

// Serialisation of record fields (little-endian).
void PutLe(std::vector<uint8_t>& b, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void PutString(std::vector<uint8_t>& b, const std::string& s) {
  PutLe(b, s.size(), 4);
  b.insert(b.end(), s.begin(), s.end());
}
void PutStringMap(std::vector<uint8_t>& b, const std::map<std::string, std::string>& m) {
  std::vector<uint8_t> body;
  for (const auto& [k, v] : m) {
    PutString(body, k);
    PutString(body, v);
  }
  PutLe(b, body.size(), 4);
  b.insert(b.end(), body.begin(), body.end());
}
void PutCountMap(std::vector<uint8_t>& b, const std::map<uint16_t, uint64_t>& m) {
  PutLe(b, m.size() * 10, 4);
  for (const auto& [k, v] : m) {
    PutLe(b, k, 2);
    PutLe(b, v, 8);
  }
}
void AppendRecord(std::vector<uint8_t>& b, uint8_t opcode, const std::vector<uint8_t>& content) {
  b.push_back(opcode);
  PutLe(b, content.size(), 8);
  b.insert(b.end(), content.begin(), content.end());
}

std::vector<uint8_t> SchemaContent(const McapSchema& s) {
  std::vector<uint8_t> c;
  PutLe(c, s.id, 2);
  PutString(c, s.name);
  PutString(c, s.encoding);
  PutLe(c, s.data.size(), 4);
  c.insert(c.end(), s.data.begin(), s.data.end());
  return c;
}

std::vector<uint8_t> ChannelContent(const McapChannel& ch) {
  std::vector<uint8_t> c;
  PutLe(c, ch.id, 2);
  PutLe(c, ch.schema_id, 2);
  PutString(c, ch.topic);
  PutString(c, ch.message_encoding);
  PutStringMap(c, ch.metadata);
  return c;
}

}  // namespace

const char* ToString(McapCompression c) {
  switch (c) {
    case McapCompression::kNone:
      return "";
    case McapCompression::kLz4:
      return "lz4";
    case McapCompression::kZstd:
      return "zstd";
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// Reader

struct McapReader::IndexEntry {
  uint64_t log_time;
  uint64_t publish_time;
  uint64_t offset;  ///< of the data: in the file (chunk < 0) or in the uncompressed chunk
  uint64_t size;
  uint32_t sequence;
  int32_t chunk;
  uint16_t channel;
};

struct McapReader::Summary {
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  bool has_statistics = false;
  McapStatistics statistics;
  uint32_t metadata_count = 0;
  std::vector<McapChunkIndex> chunk_indexes;
  struct MetadataIndex {
    uint64_t offset;
    uint64_t length;
    std::string name;
  };
  std::vector<MetadataIndex> metadata_indexes;
};

// What the scan saw, to check the summary against.
struct McapReader::ScanState {
  struct MessageIndexSeen {
    uint64_t offset;
    uint16_t channel;
    uint64_t length;
  };
  struct ChunkSeen {
    uint64_t offset;
    uint64_t length;  ///< the whole record
    std::vector<MessageIndexSeen> message_indexes;
  };
  std::vector<ChunkSeen> chunks;
  // The messages of the last chunk by their record offset in it, for its Message Index records.
  std::map<uint64_t, std::pair<uint16_t, uint64_t>> last_chunk_messages;  // channel, log_time
  std::set<uint16_t> last_chunk_channels;
  std::set<uint16_t> indexed_channels;  ///< Message Index records seen after the last chunk
  bool after_chunk = false;             ///< only Message Index records since the last chunk
  std::set<uint16_t> defined_schemas;
  std::set<uint16_t> defined_channels;
  std::vector<std::pair<uint64_t, McapMetadata>> metadata;  ///< record offset, record
  std::vector<uint64_t> metadata_lengths;
  McapStatistics statistics;
};

// Sequential reading of the file from an offset, with the CRC of every byte read.
class McapReader::Source {
 public:
  Source(McapReader* reader, uint64_t start) : reader_(reader), pos_(start) {}
  void Read(void* data, uint64_t size) {
    reader_->ReadAt(pos_, data, static_cast<size_t>(size));
    crc_.Update(data, static_cast<size_t>(size));
    pos_ += size;
  }
  // Reads past `size` bytes (for the CRC) without keeping them.
  void Skip(uint64_t size) {
    std::vector<uint8_t> buf(static_cast<size_t>(std::min<uint64_t>(size, 1 << 20)));
    while (size > 0) {
      const uint64_t n = std::min<uint64_t>(size, buf.size());
      Read(buf.data(), n);
      size -= n;
    }
  }
  uint64_t pos() const { return pos_; }
  const Crc32& crc() const { return crc_; }

 private:
  McapReader* reader_;
  uint64_t pos_;
  Crc32 crc_;
};

McapReader::Cursor::Cursor(McapReader* reader, std::vector<bool> channels)
    : reader_(reader), channels_(std::move(channels)) {}

bool McapReader::Cursor::Next(McapMessage* out) {
  while (next_ < reader_->index_.size()) {
    const IndexEntry& e = reader_->index_[next_++];
    if (!channels_.empty() && !channels_[e.channel]) continue;
    reader_->ReadMessage(e, out);
    return true;
  }
  return false;
}

McapReader::McapReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    throw BagError("cannot open '" + path + "': " + std::strerror(errno));
  }
  try {
    Open();
  } catch (...) {
    std::fclose(file_);
    file_ = nullptr;
    throw;
  }
}

McapReader::~McapReader() {
  if (file_ != nullptr) std::fclose(file_);
}

std::string McapReader::Where(uint64_t offset) const {
  return "'" + path_ + "' at offset " + std::to_string(offset);
}

void McapReader::ReadAt(uint64_t offset, void* data, size_t size) {
  if (offset + size > file_size_) {
    throw BagError(Where(offset) + ": " + std::to_string(size) +
                   " bytes run past the end of the file (" + std::to_string(file_size_) +
                   " bytes): truncated");
  }
  if (offset != file_position_ && fseeko(file_, static_cast<off_t>(offset), SEEK_SET) != 0) {
    throw BagError(Where(offset) + ": cannot seek: " + std::strerror(errno));
  }
  file_position_ = offset;
  if (size > 0 && std::fread(data, 1, size, file_) != size) {
    file_position_ = UINT64_MAX;
    throw BagError(Where(offset) + ": cannot read " + std::to_string(size) + " bytes");
  }
  file_position_ = offset + size;
}

void McapReader::Open() {
  if (fseeko(file_, 0, SEEK_END) != 0) throw BagError("cannot seek in '" + path_ + "'");
  file_size_ = static_cast<uint64_t>(ftello(file_));
  file_position_ = file_size_;

  // The magic at both ends, the Footer before the closing one.
  uint8_t magic[8] = {};
  if (file_size_ < sizeof(kMagic)) {
    throw BagError(Where(0) + ": " + std::to_string(file_size_) + " bytes, not an MCAP file");
  }
  ReadAt(0, magic, sizeof(magic));
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    throw BagError(Where(0) + ": no MCAP magic (not an MCAP file)");
  }
  if (file_size_ < 2 * sizeof(kMagic) + kRecordHeader + kFooterRecord) {
    throw BagError(Where(file_size_) + ": the file ends after " + std::to_string(file_size_) +
                   " bytes, before a Header and Footer: truncated");
  }
  ReadAt(file_size_ - 8, magic, sizeof(magic));
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    throw BagError(Where(file_size_ - 8) +
                   ": no MCAP magic at the end: the file is truncated or was not closed");
  }
  footer_offset_ = file_size_ - 8 - kFooterRecord;
  uint8_t footer[kFooterRecord];
  ReadAt(footer_offset_, footer, sizeof(footer));
  if (footer[0] != kFooter || Le64(footer + 1) != 20) {
    throw BagError(Where(footer_offset_) + ": no Footer record before the closing magic");
  }
  const uint64_t summary_start = Le64(footer + 9);
  const uint64_t summary_offset_start = Le64(footer + 17);
  const uint32_t summary_crc = Le32(footer + 25);

  // The Header: the first record.
  uint8_t head[kRecordHeader];
  ReadAt(8, head, sizeof(head));
  if (head[0] != kHeader) {
    throw BagError(Where(8) + ": the first record is a " + OpcodeName(head[0]) +
                   " record, not a Header");
  }
  const uint64_t header_length = Le64(head + 1);
  if (header_length > footer_offset_ - 8 - kRecordHeader) {
    throw BagError(Where(8) + ": a Header of " + std::to_string(header_length) +
                   " bytes runs past the Footer at offset " + std::to_string(footer_offset_));
  }
  std::vector<uint8_t> content(static_cast<size_t>(header_length));
  ReadAt(8 + kRecordHeader, content.data(), content.size());
  Fields h(content.data(), content.size(), Place{&path_, 8, "Header record"});
  profile_ = h.String("profile");
  library_ = h.String("library");

  if (summary_start != 0 || summary_offset_start != 0) {
    ReadSummary(summary_start, summary_offset_start, summary_crc);
  }
  if (!has_statistics_) Scan();
}

void McapReader::ReadSummary(uint64_t summary_start, uint64_t summary_offset_start,
                             uint32_t summary_crc) {
  const uint64_t first_record = 8 + kRecordHeader;
  const uint64_t begin = summary_start != 0 ? summary_start : summary_offset_start;
  const uint64_t end = summary_offset_start != 0 ? summary_offset_start : footer_offset_;
  if (begin < first_record || begin > end || end > footer_offset_) {
    throw BagError(Where(footer_offset_) + ": the Footer's summary_start " +
                   std::to_string(summary_start) + " and summary_offset_start " +
                   std::to_string(summary_offset_start) + " are outside the records");
  }
  // The summary and summary offset sections, and the Footer up to its CRC.
  std::vector<uint8_t> bytes(static_cast<size_t>(footer_offset_ + kRecordHeader + 16 - begin));
  ReadAt(begin, bytes.data(), bytes.size());
  if (summary_crc != 0 && summary_start != 0) {
    const uint32_t crc = ComputeCrc32(bytes.data(), bytes.size());
    if (crc != summary_crc) {
      throw BagError(Where(begin) + ": summary CRC mismatch: computed " + Hex32(crc) +
                     ", the Footer says " + Hex32(summary_crc) + " (the summary is damaged)");
    }
  }
  summary_ = std::make_unique<Summary>();
  Summary& s = *summary_;
  // The records, each in bounds; those of the summary offset section are only bounds-checked.
  uint64_t pos = begin;
  while (pos < footer_offset_) {
    const uint8_t* rec = bytes.data() + (pos - begin);
    if (footer_offset_ - pos < kRecordHeader) {
      throw BagError(Where(pos) + ": a record header runs into the Footer");
    }
    const uint8_t op = rec[0];
    const uint64_t length = Le64(rec + 1);
    if (length > footer_offset_ - pos - kRecordHeader) {
      throw BagError(Where(pos) + ": a " + OpcodeName(op) + " record of " + std::to_string(length) +
                     " bytes runs past the Footer");
    }
    const uint64_t at = pos;
    const std::string kind = OpcodeName(op) + " record";
    Fields f(rec + kRecordHeader, length, Place{&path_, at, kind.c_str()});
    if (pos < end) {
      switch (op) {
        case kSchema: {
          McapSchema schema = ParseSchema(f);
          s.schemas[schema.id] = std::move(schema);
          break;
        }
        case kChannel: {
          McapChannel channel = ParseChannel(f);
          s.channels[channel.id] = std::move(channel);
          break;
        }
        case kStatistics: {
          s.has_statistics = true;
          McapStatistics& st = s.statistics;
          st.message_count = f.U64("message_count");
          f.U16("schema_count");
          f.U32("channel_count");
          f.U32("attachment_count");
          s.metadata_count = f.U32("metadata_count");
          st.chunk_count = f.U32("chunk_count");
          st.message_start_time = f.U64("message_start_time");
          st.message_end_time = f.U64("message_end_time");
          st.channel_message_counts = f.CountMap("channel_message_counts");
          break;
        }
        case kChunkIndex: {
          McapChunkIndex ci;
          ci.message_start_time = f.U64("message_start_time");
          ci.message_end_time = f.U64("message_end_time");
          ci.chunk_start_offset = f.U64("chunk_start_offset");
          ci.chunk_length = f.U64("chunk_length");
          ci.message_index_offsets = f.CountMap("message_index_offsets");
          ci.message_index_length = f.U64("message_index_length");
          ci.compression = f.String("compression");
          ci.compressed_size = f.U64("compressed_size");
          ci.uncompressed_size = f.U64("uncompressed_size");
          s.chunk_indexes.push_back(std::move(ci));
          break;
        }
        case kMetadataIndex: {
          Summary::MetadataIndex mi;
          mi.offset = f.U64("offset");
          mi.length = f.U64("length");
          mi.name = f.String("name");
          s.metadata_indexes.push_back(std::move(mi));
          break;
        }
        default:
          break;  // attachment indexes and unknown records
      }
    }
    pos += kRecordHeader + length;
  }

  // Channels must name schemas the summary has.
  for (const auto& [id, channel] : s.channels) {
    if (channel.schema_id != 0 && s.schemas.count(channel.schema_id) == 0) {
      throw BagError(Where(begin) + ": the summary's channel " + std::to_string(id) + " (" +
                     channel.topic + ") names schema " + std::to_string(channel.schema_id) +
                     ", which the summary lacks");
    }
  }
  // With Statistics that count per channel, the summary serves topics and counts.
  if (s.has_statistics &&
      (s.statistics.message_count == 0 || !s.statistics.channel_message_counts.empty())) {
    has_statistics_ = true;
    schemas_ = s.schemas;
    channels_ = s.channels;
    statistics_ = s.statistics;
    ReadMetadataByIndex();
  }
}

void McapReader::ReadMetadataByIndex() {
  for (const Summary::MetadataIndex& mi : summary_->metadata_indexes) {
    if (mi.length < kRecordHeader || mi.offset < 8 || mi.offset > footer_offset_ ||
        mi.length > footer_offset_ - mi.offset) {
      throw BagError(Where(mi.offset) + ": a Metadata Index points outside the data section");
    }
    std::vector<uint8_t> rec(static_cast<size_t>(mi.length));
    ReadAt(mi.offset, rec.data(), rec.size());
    if (rec[0] != kMetadata || Le64(rec.data() + 1) != mi.length - kRecordHeader) {
      throw BagError(Where(mi.offset) + ": the Metadata Index '" + mi.name +
                     "' does not point at a Metadata record of its length");
    }
    metadata_.push_back(
        ParseMetadataRecord(Fields(rec.data() + kRecordHeader, mi.length - kRecordHeader,
                                   Place{&path_, mi.offset, "Metadata record"})));
  }
}

void McapReader::Scan() {
  if (scanned_) return;
  ScanState state;
  Source source(this, 0);
  uint8_t magic[8];
  source.Read(magic, sizeof(magic));
  bool data_end = false;
  while (source.pos() < footer_offset_) {
    const uint64_t at = source.pos();
    const uint32_t crc_before = source.crc().value();
    if (footer_offset_ - at < kRecordHeader) {
      throw BagError(Where(at) + ": a record header runs into the Footer at offset " +
                     std::to_string(footer_offset_) + " (truncated or damaged)");
    }
    uint8_t head[kRecordHeader];
    source.Read(head, sizeof(head));
    const uint8_t op = head[0];
    const uint64_t length = Le64(head + 1);
    if (length > footer_offset_ - at - kRecordHeader) {
      throw BagError(Where(at) + ": a " + OpcodeName(op) + " record of " + std::to_string(length) +
                     " bytes runs past the Footer at offset " + std::to_string(footer_offset_) +
                     " (truncated or damaged)");
    }
    if (op != kMessageIndex) FinishMessageIndexRun(state);
    if (op == kDataEnd) {
      uint8_t crc_field[4] = {};
      if (length < 4)
        throw BagError(Where(at) + ": a Data End record of " + std::to_string(length) + " bytes");
      source.Read(crc_field, 4);
      source.Skip(length - 4);
      const uint32_t stated = Le32(crc_field);
      if (stated != 0 && stated != crc_before) {
        throw BagError(Where(at) + ": data section CRC mismatch: computed " + Hex32(crc_before) +
                       ", Data End says " + Hex32(stated) + " (the data section is damaged)");
      }
      data_end = true;
      break;
    }
    if (op == kFooter) throw BagError(Where(at) + ": a Footer before the end of the file");
    if (op == kHeader && at != 8) throw BagError(Where(at) + ": a second Header record");
    if (op == kChunk) {
      ScanChunk(source, state, at, length);
    } else {
      ScanRecord(source, state, op, at, length);
    }
  }
  FinishMessageIndexRun(state);
  // Without a Data End record, the summary's records would have been read as data.
  if (!data_end && summary_ != nullptr) {
    throw BagError(Where(footer_offset_) + ": no Data End record before the summary section");
  }

  std::stable_sort(index_.begin(), index_.end(), [](const IndexEntry& a, const IndexEntry& b) {
    return a.log_time < b.log_time;
  });
  state.statistics.chunk_count = static_cast<uint32_t>(chunks_.size());
  if (summary_ != nullptr) VerifyAgainstSummary(state);
  if (!has_statistics_) {
    statistics_ = state.statistics;
    for (auto& [offset, m] : state.metadata) metadata_.push_back(std::move(m));
  }
  scanned_ = true;
}

void McapReader::FinishMessageIndexRun(ScanState& state) {
  if (!state.after_chunk) return;
  state.after_chunk = false;
  // Either no Message Index records follow a chunk, or one for each of its channels.
  if (!state.indexed_channels.empty() && state.indexed_channels != state.last_chunk_channels) {
    throw BagError(Where(state.chunks.back().offset) +
                   ": the Message Index records after the chunk do not cover its channels");
  }
}

void McapReader::ScanRecord(Source& source, ScanState& state, uint8_t op, uint64_t at,
                            uint64_t length) {
  // Records whose content is not needed are read through for the CRC.
  if (op != kSchema && op != kChannel && op != kMessage && op != kMessageIndex && op != kMetadata) {
    source.Skip(length);
    return;
  }
  // A message's data is not kept: the index remembers where it is.
  const uint64_t keep = op == kMessage ? std::min<uint64_t>(length, kMessageFields) : length;
  std::vector<uint8_t> content(static_cast<size_t>(keep));
  source.Read(content.data(), keep);
  source.Skip(length - keep);
  const std::string kind = OpcodeName(op) + " record";
  Fields f(content.data(), keep, Place{&path_, at, kind.c_str()});
  switch (op) {
    case kSchema: {
      McapSchema s = ParseSchema(f);
      const auto it = schemas_.find(s.id);
      if (it != schemas_.end() && !Same(it->second, s)) {
        throw BagError(Where(at) + ": a second, different Schema record with id " +
                       std::to_string(s.id));
      }
      state.defined_schemas.insert(s.id);
      schemas_[s.id] = std::move(s);
      break;
    }
    case kChannel: {
      McapChannel c = ParseChannel(f);
      if (c.schema_id != 0 && state.defined_schemas.count(c.schema_id) == 0) {
        throw BagError(Where(at) + ": channel " + std::to_string(c.id) + " (" + c.topic +
                       ") names schema " + std::to_string(c.schema_id) + ", not defined before it");
      }
      const auto it = channels_.find(c.id);
      if (it != channels_.end() && !Same(it->second, c)) {
        throw BagError(Where(at) + ": a second, different Channel record with id " +
                       std::to_string(c.id));
      }
      state.defined_channels.insert(c.id);
      channels_[c.id] = std::move(c);
      break;
    }
    case kMessage: {
      IndexEntry e{};
      e.channel = f.U16("channel_id");
      e.sequence = f.U32("sequence");
      e.log_time = f.U64("log_time");
      e.publish_time = f.U64("publish_time");
      e.offset = at + kRecordHeader + kMessageFields;
      e.size = length - kMessageFields;
      e.chunk = -1;
      if (state.defined_channels.count(e.channel) == 0) {
        throw BagError(Where(at) + ": a message on channel " + std::to_string(e.channel) +
                       ", not defined before it");
      }
      McapStatistics& st = state.statistics;
      st.message_start_time =
          st.message_count == 0 ? e.log_time : std::min(st.message_start_time, e.log_time);
      st.message_end_time = std::max(st.message_end_time, e.log_time);
      ++st.message_count;
      ++st.channel_message_counts[e.channel];
      index_.push_back(e);
      break;
    }
    case kMessageIndex: {
      if (!state.after_chunk) {
        throw BagError(Where(at) + ": a Message Index record that does not follow a chunk");
      }
      const uint16_t channel = f.U16("channel_id");
      Fields entries = f.Sub("records");
      uint64_t count = 0;
      while (entries.remaining() > 0) {
        const uint64_t log_time = entries.U64("records");
        const uint64_t offset = entries.U64("records");
        const auto it = state.last_chunk_messages.find(offset);
        if (it == state.last_chunk_messages.end() || it->second.first != channel ||
            it->second.second != log_time) {
          throw BagError(Where(at) + ": the Message Index for channel " + std::to_string(channel) +
                         " points at offset " + std::to_string(offset) +
                         " of the chunk, where no message of that channel and time is");
        }
        ++count;
      }
      uint64_t in_chunk = 0;
      for (const auto& [offset, m] : state.last_chunk_messages) in_chunk += m.first == channel;
      if (count != in_chunk || !state.indexed_channels.insert(channel).second) {
        throw BagError(Where(at) + ": the Message Index for channel " + std::to_string(channel) +
                       " lists " + std::to_string(count) + " messages, the chunk has " +
                       std::to_string(in_chunk));
      }
      state.chunks.back().message_indexes.push_back({at, channel, kRecordHeader + length});
      break;
    }
    case kMetadata:
      state.metadata.emplace_back(at, ParseMetadataRecord(f));
      state.metadata_lengths.push_back(kRecordHeader + length);
      break;
    default:
      break;
  }
}

void McapReader::ScanChunk(Source& source, ScanState& state, uint64_t at, uint64_t length) {
  if (length > kMaxChunkBytes) {
    throw BagError(Where(at) + ": a chunk of " + std::to_string(length) +
                   " bytes (this reader takes up to 4 GiB)");
  }
  std::vector<uint8_t> content(static_cast<size_t>(length));
  source.Read(content.data(), length);
  const Place place{&path_, at, "Chunk record"};
  Fields f(content.data(), length, place);
  McapChunkInfo info;
  info.offset = at;
  const uint64_t start = f.U64("message_start_time");
  const uint64_t end = f.U64("message_end_time");
  info.uncompressed_size = f.U64("uncompressed_size");
  info.uncompressed_crc = f.U32("uncompressed_crc");
  info.compression = f.String("compression");
  info.compressed_size = f.U64("records");
  const uint8_t* payload = f.here();
  f.Skip(info.compressed_size, "records");
  if (info.uncompressed_size > kMaxChunkBytes) {
    throw BagError(Where(at) + ": a chunk of " + std::to_string(info.uncompressed_size) +
                   " uncompressed bytes (this reader takes up to 4 GiB)");
  }
  const std::vector<uint8_t> data =
      Decompress(info.compression, payload, info.compressed_size, info.uncompressed_size, place);
  if (info.uncompressed_crc != 0) {
    const uint32_t crc = ComputeCrc32(data.data(), data.size());
    if (crc != info.uncompressed_crc) {
      throw BagError(Where(at) + ": chunk CRC mismatch: computed " + Hex32(crc) +
                     ", the chunk says " + Hex32(info.uncompressed_crc) +
                     " (the chunk is damaged)");
    }
  }

  // The records inside: schemas, channels and messages.
  const int32_t chunk = static_cast<int32_t>(chunks_.size());
  state.last_chunk_messages.clear();
  state.last_chunk_channels.clear();
  state.indexed_channels.clear();
  uint64_t pos = 0;
  uint64_t first = UINT64_MAX;
  uint64_t last = 0;
  while (pos < data.size()) {
    if (data.size() - pos < kRecordHeader) {
      throw BagError(Where(at) + ": a record header at offset " + std::to_string(pos) +
                     " of the chunk runs past its end");
    }
    const uint8_t op = data[pos];
    const uint64_t rlen = Le64(data.data() + pos + 1);
    if (rlen > data.size() - pos - kRecordHeader) {
      throw BagError(Where(at) + ": a " + OpcodeName(op) + " record of " + std::to_string(rlen) +
                     " bytes at offset " + std::to_string(pos) + " of the chunk runs past its end");
    }
    const std::string kind = OpcodeName(op) + " record";
    Fields r(data.data() + pos + kRecordHeader, rlen, Place{&path_, pos, kind.c_str(), true, at});
    if (op == kSchema) {
      McapSchema s = ParseSchema(r);
      const auto it = schemas_.find(s.id);
      if (it != schemas_.end() && !Same(it->second, s)) {
        throw BagError(Where(at) + ": a second, different Schema record with id " +
                       std::to_string(s.id) + " in the chunk");
      }
      state.defined_schemas.insert(s.id);
      schemas_[s.id] = std::move(s);
    } else if (op == kChannel) {
      McapChannel c = ParseChannel(r);
      if (c.schema_id != 0 && state.defined_schemas.count(c.schema_id) == 0) {
        throw BagError(Where(at) + ": channel " + std::to_string(c.id) + " (" + c.topic +
                       ") in the chunk names schema " + std::to_string(c.schema_id) +
                       ", not defined before it");
      }
      const auto it = channels_.find(c.id);
      if (it != channels_.end() && !Same(it->second, c)) {
        throw BagError(Where(at) + ": a second, different Channel record with id " +
                       std::to_string(c.id) + " in the chunk");
      }
      state.defined_channels.insert(c.id);
      channels_[c.id] = std::move(c);
    } else if (op == kMessage) {
      IndexEntry e{};
      e.channel = r.U16("channel_id");
      e.sequence = r.U32("sequence");
      e.log_time = r.U64("log_time");
      e.publish_time = r.U64("publish_time");
      e.offset = pos + kRecordHeader + kMessageFields;
      e.size = rlen - kMessageFields;
      e.chunk = chunk;
      if (state.defined_channels.count(e.channel) == 0) {
        throw BagError(Where(at) + ": a message at offset " + std::to_string(pos) +
                       " of the chunk is on channel " + std::to_string(e.channel) +
                       ", not defined before it");
      }
      first = std::min(first, e.log_time);
      last = std::max(last, e.log_time);
      McapStatistics& st = state.statistics;
      st.message_start_time =
          st.message_count == 0 ? e.log_time : std::min(st.message_start_time, e.log_time);
      st.message_end_time = std::max(st.message_end_time, e.log_time);
      ++st.message_count;
      ++st.channel_message_counts[e.channel];
      state.last_chunk_messages[pos] = {e.channel, e.log_time};
      state.last_chunk_channels.insert(e.channel);
      index_.push_back(e);
      ++info.message_count;
    }
    pos += kRecordHeader + rlen;
  }
  if (info.message_count > 0 && (first < start || last > end)) {
    throw BagError(Where(at) + ": the chunk says its messages span [" + std::to_string(start) +
                   ", " + std::to_string(end) + "] ns, they span [" + std::to_string(first) + ", " +
                   std::to_string(last) + "]");
  }
  chunks_.push_back(info);
  chunk_payload_offsets_.push_back(at + kRecordHeader +
                                   static_cast<uint64_t>(payload - content.data()));
  state.chunks.push_back({at, kRecordHeader + length, {}});
  state.after_chunk = true;
}

void McapReader::VerifyAgainstSummary(const ScanState& state) {
  const Summary& s = *summary_;
  const auto disagree = [&](const std::string& what) {
    return BagError("'" + path_ + "': the summary disagrees with the data section: " + what);
  };
  for (const auto& [id, schema] : s.schemas) {
    const auto it = schemas_.find(id);
    if (it == schemas_.end() || !Same(it->second, schema)) {
      throw disagree("schema " + std::to_string(id) + " differs or is not in the data");
    }
  }
  for (const auto& [id, channel] : s.channels) {
    const auto it = channels_.find(id);
    if (it == channels_.end() || !Same(it->second, channel)) {
      throw disagree("channel " + std::to_string(id) + " differs or is not in the data");
    }
  }
  const McapStatistics& seen = state.statistics;
  if (s.has_statistics) {
    const McapStatistics& st = s.statistics;
    if (st.message_count != seen.message_count) {
      throw disagree("Statistics count " + std::to_string(st.message_count) +
                     " messages, the data has " + std::to_string(seen.message_count));
    }
    if (st.chunk_count != seen.chunk_count) {
      throw disagree("Statistics count " + std::to_string(st.chunk_count) +
                     " chunks, the data has " + std::to_string(seen.chunk_count));
    }
    if (seen.message_count > 0 && (st.message_start_time != seen.message_start_time ||
                                   st.message_end_time != seen.message_end_time)) {
      throw disagree("the Statistics time range differs from the messages'");
    }
    if (s.metadata_count != state.metadata.size()) {
      throw disagree("Statistics count " + std::to_string(s.metadata_count) +
                     " metadata records, the data has " + std::to_string(state.metadata.size()));
    }
    for (const auto& [channel, n] : st.channel_message_counts) {
      const auto it = seen.channel_message_counts.find(channel);
      const uint64_t have = it == seen.channel_message_counts.end() ? 0 : it->second;
      if (n != have) {
        throw disagree("Statistics count " + std::to_string(n) + " messages on channel " +
                       std::to_string(channel) + ", the data has " + std::to_string(have));
      }
    }
    if (!st.channel_message_counts.empty()) {
      for (const auto& [channel, n] : seen.channel_message_counts) {
        if (st.channel_message_counts.count(channel) == 0) {
          throw disagree("Statistics lack channel " + std::to_string(channel));
        }
      }
    }
  }
  // Chunk indexes: one per chunk, each true to its chunk and its message indexes.
  if (!s.chunk_indexes.empty()) {
    if (s.chunk_indexes.size() != chunks_.size()) {
      throw disagree(std::to_string(s.chunk_indexes.size()) + " Chunk Index records for " +
                     std::to_string(chunks_.size()) + " chunks");
    }
    std::map<uint64_t, size_t> by_offset;
    for (size_t i = 0; i < chunks_.size(); ++i) by_offset[chunks_[i].offset] = i;
    for (const McapChunkIndex& ci : s.chunk_indexes) {
      const auto it = by_offset.find(ci.chunk_start_offset);
      const std::string which =
          "the Chunk Index for offset " + std::to_string(ci.chunk_start_offset);
      if (it == by_offset.end()) throw disagree(which + ": no chunk there");
      const McapChunkInfo& c = chunks_[it->second];
      const ScanState::ChunkSeen& cs = state.chunks[it->second];
      if (ci.chunk_length != cs.length || ci.compression != c.compression ||
          ci.compressed_size != c.compressed_size || ci.uncompressed_size != c.uncompressed_size) {
        throw disagree(which + ": length, compression or sizes differ from the chunk's");
      }
      uint64_t index_length = 0;
      std::map<uint16_t, uint64_t> offsets;
      for (const ScanState::MessageIndexSeen& m : cs.message_indexes) {
        index_length += m.length;
        offsets[m.channel] = m.offset;
      }
      if (!ci.message_index_offsets.empty() &&
          (ci.message_index_offsets != offsets || ci.message_index_length != index_length)) {
        throw disagree(which + ": message index offsets or length differ from the records");
      }
    }
  }
  // Metadata indexes: each at a Metadata record of its name and length.
  if (!s.metadata_indexes.empty()) {
    if (s.metadata_indexes.size() != state.metadata.size()) {
      throw disagree(std::to_string(s.metadata_indexes.size()) + " Metadata Index records for " +
                     std::to_string(state.metadata.size()) + " metadata records");
    }
    for (const Summary::MetadataIndex& mi : s.metadata_indexes) {
      bool found = false;
      for (size_t i = 0; i < state.metadata.size(); ++i) {
        found = found ||
                (state.metadata[i].first == mi.offset && state.metadata[i].second.name == mi.name &&
                 state.metadata_lengths[i] == mi.length);
      }
      if (!found) throw disagree("the Metadata Index '" + mi.name + "' matches no record");
    }
  }
}

const std::vector<uint8_t>& McapReader::ChunkData(size_t chunk) {
  for (auto it = chunk_cache_.begin(); it != chunk_cache_.end(); ++it) {
    if (it->first == chunk) {
      chunk_cache_.splice(chunk_cache_.begin(), chunk_cache_, it);
      return chunk_cache_.front().second;
    }
  }
  const McapChunkInfo& info = chunks_[chunk];
  std::vector<uint8_t> payload(static_cast<size_t>(info.compressed_size));
  ReadAt(chunk_payload_offsets_[chunk], payload.data(), payload.size());
  std::vector<uint8_t> data =
      Decompress(info.compression, payload.data(), payload.size(), info.uncompressed_size,
                 Place{&path_, info.offset, "Chunk record"});
  // The file may have changed since the scan.
  if (info.uncompressed_crc != 0 &&
      ComputeCrc32(data.data(), data.size()) != info.uncompressed_crc) {
    throw BagError(Where(info.offset) + ": chunk CRC mismatch on reading again (the file changed)");
  }
  chunk_cache_.emplace_front(chunk, std::move(data));
  if (chunk_cache_.size() > kChunkCacheSize) chunk_cache_.pop_back();
  return chunk_cache_.front().second;
}

void McapReader::ReadMessage(const IndexEntry& e, McapMessage* out) {
  out->channel_id = e.channel;
  out->sequence = e.sequence;
  out->log_time = e.log_time;
  out->publish_time = e.publish_time;
  out->data.resize(static_cast<size_t>(e.size));
  if (e.chunk < 0) {
    ReadAt(e.offset, out->data.data(), out->data.size());
  } else {
    const std::vector<uint8_t>& data = ChunkData(static_cast<size_t>(e.chunk));
    std::copy(data.begin() + static_cast<std::ptrdiff_t>(e.offset),
              data.begin() + static_cast<std::ptrdiff_t>(e.offset + e.size), out->data.begin());
  }
}

const std::vector<McapChunkInfo>& McapReader::Chunks() {
  Scan();
  return chunks_;
}

McapReader::Cursor McapReader::Messages(const std::vector<uint16_t>& channel_ids) {
  Scan();
  std::vector<bool> channels;
  if (!channel_ids.empty()) {
    channels.assign(65536, false);
    for (const uint16_t id : channel_ids) channels[id] = true;
  }
  return Cursor(this, std::move(channels));
}

void McapReader::ForEach(const std::vector<uint16_t>& channel_ids,
                         const std::function<bool(const McapMessage&)>& fn) {
  Cursor cursor = Messages(channel_ids);
  McapMessage m;
  while (cursor.Next(&m)) {
    if (!fn(m)) return;
  }
}

// ---------------------------------------------------------------------------------------------
// Writer

McapWriter::McapWriter(const std::string& path, const McapWriterOptions& options)
    : path_(path), options_(options) {
  if (std::filesystem::exists(path)) throw BagError("'" + path + "' exists; not overwriting it");
  if (options.chunk_size == 0) throw BagError("McapWriter: chunk_size must be positive");
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    throw BagError("cannot create '" + path + "': " + std::strerror(errno));
  }
  Put(kMagic, sizeof(kMagic));
  std::vector<uint8_t> header;
  PutString(header, options.profile);
  PutString(header, options.library);
  PutRecord(kHeader, header);
}

McapWriter::~McapWriter() {
  try {
    Close();
  } catch (const BagError&) {
    // Nothing more can be saved; the file lacks its end and readers refuse it.
  }
  if (file_ != nullptr) std::fclose(file_);
}

void McapWriter::CheckOpen() const {
  if (section_ != Section::kData || file_ == nullptr || closing_) {
    throw BagError("'" + path_ + "' is closed");
  }
}

void McapWriter::Put(const void* data, size_t size) {
  if (size > 0 && std::fwrite(data, 1, size, file_) != size) {
    throw BagError("cannot write '" + path_ + "': " + std::strerror(errno));
  }
  position_ += size;
  if (section_ == Section::kData) data_crc_.Update(data, size);
  if (section_ == Section::kSummary) summary_crc_.Update(data, size);
}

void McapWriter::PutRecord(uint8_t opcode, const std::vector<uint8_t>& content) {
  uint8_t head[kRecordHeader];
  head[0] = opcode;
  for (int i = 0; i < 8; ++i) head[1 + i] = static_cast<uint8_t>(content.size() >> (8 * i));
  Put(head, sizeof(head));
  Put(content.data(), content.size());
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  CheckOpen();
  if (schemas_.size() >= 65535) throw BagError("'" + path_ + "': more than 65535 schemas");
  McapSchema s;
  s.id = static_cast<uint16_t>(schemas_.size() + 1);
  s.name = name;
  s.encoding = encoding;
  s.data.assign(data.begin(), data.end());
  AppendRecord(chunk_, kSchema, SchemaContent(s));
  schemas_[s.id] = s;
  return s.id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic,
                                const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  CheckOpen();
  if (schema_id != 0 && schemas_.count(schema_id) == 0) {
    throw BagError("'" + path_ + "': channel " + topic + " names schema " +
                   std::to_string(schema_id) + ", which was not added");
  }
  if (channels_.size() >= 65535) throw BagError("'" + path_ + "': more than 65535 channels");
  McapChannel c;
  c.id = static_cast<uint16_t>(channels_.size() + 1);
  c.schema_id = schema_id;
  c.topic = topic;
  c.message_encoding = message_encoding;
  c.metadata = metadata;
  AppendRecord(chunk_, kChannel, ChannelContent(c));
  channels_[c.id] = c;
  statistics_.channel_message_counts[c.id] = 0;
  return c.id;
}

void McapWriter::Write(uint16_t channel_id, uint32_t sequence, uint64_t log_time,
                       uint64_t publish_time, const uint8_t* data, size_t size) {
  CheckOpen();
  if (channels_.count(channel_id) == 0) {
    throw BagError("'" + path_ + "': a message on channel " + std::to_string(channel_id) +
                   ", which was not added");
  }
  chunk_message_index_[channel_id].emplace_back(log_time, chunk_.size());
  chunk_.push_back(kMessage);
  PutLe(chunk_, kMessageFields + size, 8);
  PutLe(chunk_, channel_id, 2);
  PutLe(chunk_, sequence, 4);
  PutLe(chunk_, log_time, 8);
  PutLe(chunk_, publish_time, 8);
  chunk_.insert(chunk_.end(), data, data + size);
  chunk_start_ = chunk_has_messages_ ? std::min(chunk_start_, log_time) : log_time;
  chunk_end_ = chunk_has_messages_ ? std::max(chunk_end_, log_time) : log_time;
  chunk_has_messages_ = true;
  McapStatistics& st = statistics_;
  st.message_start_time =
      st.message_count == 0 ? log_time : std::min(st.message_start_time, log_time);
  st.message_end_time = st.message_count == 0 ? log_time : std::max(st.message_end_time, log_time);
  ++st.message_count;
  ++st.channel_message_counts[channel_id];
  if (chunk_.size() >= options_.chunk_size) FlushChunk();
}

void McapWriter::AddMetadata(const std::string& name,
                             const std::map<std::string, std::string>& metadata) {
  CheckOpen();
  std::vector<uint8_t> content;
  PutString(content, name);
  PutStringMap(content, metadata);
  const uint64_t offset = position_;
  PutRecord(kMetadata, content);
  metadata_index_.push_back({offset, position_ - offset, name});
  ++metadata_count_;
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  const uint32_t crc = ComputeCrc32(chunk_.data(), chunk_.size());
  const std::vector<uint8_t> compressed = Compress(options_.compression, chunk_, path_);
  McapChunkIndex ci;
  ci.message_start_time = chunk_has_messages_ ? chunk_start_ : 0;
  ci.message_end_time = chunk_has_messages_ ? chunk_end_ : 0;
  ci.compression = ToString(options_.compression);
  ci.compressed_size = compressed.size();
  ci.uncompressed_size = chunk_.size();
  // The Chunk record.
  std::vector<uint8_t> head;
  PutLe(head, ci.message_start_time, 8);
  PutLe(head, ci.message_end_time, 8);
  PutLe(head, ci.uncompressed_size, 8);
  PutLe(head, crc, 4);
  PutString(head, ci.compression);
  PutLe(head, compressed.size(), 8);
  ci.chunk_start_offset = position_;
  uint8_t record_head[kRecordHeader];
  record_head[0] = kChunk;
  const uint64_t length = head.size() + compressed.size();
  for (int i = 0; i < 8; ++i) record_head[1 + i] = static_cast<uint8_t>(length >> (8 * i));
  Put(record_head, sizeof(record_head));
  Put(head.data(), head.size());
  Put(compressed.data(), compressed.size());
  ci.chunk_length = position_ - ci.chunk_start_offset;
  // One Message Index per channel with messages in the chunk, entries in log_time order.
  const uint64_t index_start = position_;
  for (auto& [channel, entries] : chunk_message_index_) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<uint8_t> content;
    PutLe(content, channel, 2);
    PutLe(content, entries.size() * 16, 4);
    for (const auto& [log_time, offset] : entries) {
      PutLe(content, log_time, 8);
      PutLe(content, offset, 8);
    }
    ci.message_index_offsets[channel] = position_;
    PutRecord(kMessageIndex, content);
  }
  ci.message_index_length = position_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  ++statistics_.chunk_count;
  chunk_.clear();
  chunk_message_index_.clear();
  chunk_has_messages_ = false;
}

void McapWriter::Close() {
  if (file_ == nullptr || closing_) return;
  closing_ = true;  // a failed Close() is not tried again
  FlushChunk();
  std::vector<uint8_t> data_end;
  PutLe(data_end, data_crc_.value(), 4);
  PutRecord(kDataEnd, data_end);

  // The summary: one group per opcode, then an offset record per group.
  section_ = Section::kSummary;
  const uint64_t summary_start = position_;
  std::vector<std::tuple<uint8_t, uint64_t, uint64_t>> groups;
  const auto group = [&](uint8_t opcode, const std::function<void()>& write) {
    const uint64_t start = position_;
    write();
    if (position_ > start) groups.emplace_back(opcode, start, position_ - start);
  };
  group(kSchema, [&] {
    for (const auto& [id, s] : schemas_) PutRecord(kSchema, SchemaContent(s));
  });
  group(kChannel, [&] {
    for (const auto& [id, c] : channels_) PutRecord(kChannel, ChannelContent(c));
  });
  group(kStatistics, [&] {
    std::vector<uint8_t> s;
    PutLe(s, statistics_.message_count, 8);
    PutLe(s, schemas_.size(), 2);
    PutLe(s, channels_.size(), 4);
    PutLe(s, 0, 4);  // attachments
    PutLe(s, metadata_count_, 4);
    PutLe(s, statistics_.chunk_count, 4);
    PutLe(s, statistics_.message_start_time, 8);
    PutLe(s, statistics_.message_end_time, 8);
    PutCountMap(s, statistics_.channel_message_counts);
    PutRecord(kStatistics, s);
  });
  group(kMetadataIndex, [&] {
    for (const MetadataIndex& mi : metadata_index_) {
      std::vector<uint8_t> c;
      PutLe(c, mi.offset, 8);
      PutLe(c, mi.length, 8);
      PutString(c, mi.name);
      PutRecord(kMetadataIndex, c);
    }
  });
  group(kChunkIndex, [&] {
    for (const McapChunkIndex& ci : chunk_indexes_) {
      std::vector<uint8_t> c;
      PutLe(c, ci.message_start_time, 8);
      PutLe(c, ci.message_end_time, 8);
      PutLe(c, ci.chunk_start_offset, 8);
      PutLe(c, ci.chunk_length, 8);
      PutCountMap(c, ci.message_index_offsets);
      PutLe(c, ci.message_index_length, 8);
      PutString(c, ci.compression);
      PutLe(c, ci.compressed_size, 8);
      PutLe(c, ci.uncompressed_size, 8);
      PutRecord(kChunkIndex, c);
    }
  });
  const uint64_t summary_offset_start = position_;
  for (const auto& [opcode, start, length] : groups) {
    std::vector<uint8_t> o;
    o.push_back(opcode);
    PutLe(o, start, 8);
    PutLe(o, length, 8);
    PutRecord(kSummaryOffset, o);
  }
  // The Footer: its CRC covers the summary sections and the Footer up to the CRC itself.
  std::vector<uint8_t> footer;
  footer.push_back(kFooter);
  PutLe(footer, 20, 8);
  PutLe(footer, summary_start, 8);
  PutLe(footer, summary_offset_start, 8);
  Put(footer.data(), footer.size());
  section_ = Section::kEnd;
  std::vector<uint8_t> crc;
  PutLe(crc, summary_crc_.value(), 4);
  Put(crc.data(), crc.size());
  Put(kMagic, sizeof(kMagic));
  std::FILE* f = file_;
  file_ = nullptr;
  if (std::fclose(f) != 0) {
    throw BagError("cannot write '" + path_ + "': " + std::strerror(errno));
  }
}

}  // namespace tevir::bag::rosbag2
