#include "safeteleop/io/mcap.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <limits>

#include "safeteleop/core/error.hpp"

namespace safeteleop::io {

namespace {

// Opcodes of the MCAP specification.
constexpr std::uint8_t kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05,
                       kChunk = 0x06, kMessageIndex = 0x07, kChunkIndex = 0x08, kStatistics = 0x0B,
                       kSummaryOffset = 0x0E, kDataEnd = 0x0F;
constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

void u8(std::string& s, std::uint8_t v) { s.push_back(static_cast<char>(v)); }
void u16(std::string& s, std::uint16_t v) {
  for (int k = 0; k < 2; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}
void u32(std::string& s, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}
void u64(std::string& s, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}
void str(std::string& s, std::string_view v) {
  u32(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
/// opcode | u64 length | content
std::string record(std::uint8_t opcode, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  u8(r, opcode);
  u64(r, content.size());
  r += content;
  return r;
}
std::uint32_t crc32_of(std::uint32_t crc, std::string_view bytes) {
  return static_cast<std::uint32_t>(
      ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
}

}  // namespace

McapWriter::McapWriter(const std::string& path, McapOptions options)
    : path_(path), options_(std::move(options)), out_(path, std::ios::binary | std::ios::trunc) {
  if (!out_) throw InvalidArgument(path + ": cannot write the MCAP file");
  require(options_.chunk_size >= 1024, "mcap.chunk_size", "must be >= 1024 bytes", options_.chunk_size);
  data_crc_ = static_cast<std::uint32_t>(::crc32(0L, Z_NULL, 0));
  emit(std::string(kMagic, sizeof kMagic));
  std::string header;
  str(header, options_.profile);
  str(header, options_.library);
  emit(record(kHeader, header));
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (...) {  // a destructor does not throw; call close() to see the error
  }
}

void McapWriter::emit(const std::string& bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw InvalidArgument(path_ + ": write failed");
  data_crc_ = crc32_of(data_crc_, bytes);
  offset_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(std::string_view name, std::string_view encoding,
                                     std::string_view data) {
  require(!closed_, "mcap", "the file is closed");
  require(schema_records_.size() < 65534, "mcap", "too many schemas");
  const auto id = static_cast<std::uint16_t>(schema_records_.size() + 1);
  std::string c;
  u16(c, id);
  str(c, name);
  str(c, encoding);
  str(c, data);  // uint32-length-prefixed bytes
  schema_records_.push_back(record(kSchema, c));
  emit(schema_records_.back());  // in the data section too, before any message of it (streaming readers)
  return id;
}

std::uint16_t McapWriter::add_channel(std::string_view topic, std::string_view message_encoding,
                                      std::uint16_t schema_id,
                                      const std::map<std::string, std::string>& metadata) {
  require(!closed_, "mcap", "the file is closed");
  require(schema_id <= schema_records_.size(), "mcap.schema_id", "names no schema", schema_id);
  require(channel_records_.size() < 65535, "mcap", "too many channels");
  const auto id = static_cast<std::uint16_t>(channel_records_.size());
  std::string c;
  u16(c, id);
  u16(c, schema_id);
  str(c, topic);
  str(c, message_encoding);
  std::string map;
  for (const auto& [k, v] : metadata) {
    str(map, k);
    str(map, v);
  }
  u32(c, static_cast<std::uint32_t>(map.size()));
  c += map;
  channel_records_.push_back(record(kChannel, c));
  channel_schema_[id] = schema_id;
  emit(channel_records_.back());
  return id;
}

void McapWriter::write(std::uint16_t channel_id, std::uint64_t time_ns, std::string_view data) {
  require(!closed_, "mcap", "the file is closed");
  require(channel_schema_.count(channel_id) == 1, "mcap.channel_id", "names no channel", channel_id);
  std::string c;
  u16(c, channel_id);
  u32(c, sequence_[channel_id]++);
  u64(c, time_ns);  // log time
  u64(c, time_ns);  // publish time
  c.append(data);
  const std::uint64_t at = chunk_records_.size();
  chunk_records_ += record(kMessage, c);
  chunk_index_[channel_id].emplace_back(time_ns, at);
  if (chunk_empty_) {
    chunk_start_ = chunk_end_ = time_ns;
    chunk_empty_ = false;
  }
  chunk_start_ = std::min(chunk_start_, time_ns);
  chunk_end_ = std::max(chunk_end_, time_ns);
  if (message_count_ == 0) start_time_ = end_time_ = time_ns;
  start_time_ = std::min(start_time_, time_ns);
  end_time_ = std::max(end_time_, time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_records_.size() >= options_.chunk_size) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_empty_) return;
  std::string compressed;
  std::string compression;
  if (options_.compression == McapCompression::zstd) {
    compression = "zstd";
    compressed.resize(ZSTD_compressBound(chunk_records_.size()));
    const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_records_.data(),
                                        chunk_records_.size(), options_.zstd_level);
    if (ZSTD_isError(n) != 0) throw InvalidArgument(path_ + ": zstd: " + ZSTD_getErrorName(n));
    compressed.resize(n);
  } else {
    compressed = chunk_records_;
  }
  std::string c;
  u64(c, chunk_start_);
  u64(c, chunk_end_);
  u64(c, chunk_records_.size());
  u32(c, crc32_of(static_cast<std::uint32_t>(::crc32(0L, Z_NULL, 0)), chunk_records_));
  str(c, compression);
  u64(c, compressed.size());
  c += compressed;
  ChunkIndex index{chunk_start_, chunk_end_, offset_, 0, 0, compressed.size(), chunk_records_.size(), {}};
  const std::string chunk = record(kChunk, c);
  index.length = chunk.size();
  emit(chunk);
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    u16(m, channel);
    u32(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      u64(m, time);
      u64(m, at);
    }
    index.index_offsets[channel] = offset_;
    emit(record(kMessageIndex, m));
  }
  index.index_length = offset_ - indexes_start;
  chunks_.push_back(index);
  chunk_records_.clear();
  chunk_index_.clear();
  chunk_empty_ = true;
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  flush_chunk();
  std::string data_end;
  u32(data_end, data_crc_);
  emit(record(kDataEnd, data_end));

  // Summary: schemas, channels, statistics, chunk indexes; then one summary offset per group.
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = static_cast<std::uint32_t>(::crc32(0L, Z_NULL, 0));
  std::string summary;
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  const auto group = [&](std::uint8_t opcode, const std::vector<std::string>& records) {
    if (records.empty()) return;
    const std::uint64_t start = summary_start + summary.size();
    for (const std::string& r : records) summary += r;
    groups.push_back({opcode, start, summary_start + summary.size() - start});
  };
  group(kSchema, schema_records_);
  group(kChannel, channel_records_);
  std::string stats;
  u64(stats, message_count_);
  u16(stats, static_cast<std::uint16_t>(schema_records_.size()));
  u32(stats, static_cast<std::uint32_t>(channel_records_.size()));
  u32(stats, 0);  // attachments
  u32(stats, 0);  // metadata
  u32(stats, static_cast<std::uint32_t>(chunks_.size()));
  u64(stats, start_time_);
  u64(stats, end_time_);
  std::string counts;
  for (const auto& [channel, n] : channel_counts_) {
    u16(counts, channel);
    u64(counts, n);
  }
  u32(stats, static_cast<std::uint32_t>(counts.size()));
  stats += counts;
  group(kStatistics, {record(kStatistics, stats)});
  std::vector<std::string> chunk_indexes;
  for (const ChunkIndex& ci : chunks_) {
    std::string c;
    u64(c, ci.start_time);
    u64(c, ci.end_time);
    u64(c, ci.offset);
    u64(c, ci.length);
    std::string offsets;
    for (const auto& [channel, at] : ci.index_offsets) {
      u16(offsets, channel);
      u64(offsets, at);
    }
    u32(c, static_cast<std::uint32_t>(offsets.size()));
    c += offsets;
    u64(c, ci.index_length);
    str(c, options_.compression == McapCompression::zstd ? "zstd" : "");
    u64(c, ci.compressed_size);
    u64(c, ci.uncompressed_size);
    chunk_indexes.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, chunk_indexes);
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const Group& g : groups) {
    std::string c;
    u8(c, g.opcode);
    u64(c, g.start);
    u64(c, g.length);
    summary += record(kSummaryOffset, c);
  }
  std::string footer;
  u8(footer, kFooter);
  u64(footer, 8 + 8 + 4);
  u64(footer, summary_start);
  u64(footer, summary_offset_start);
  summary_crc = crc32_of(summary_crc, summary);
  summary_crc = crc32_of(summary_crc, footer);  // through summary_offset_start
  u32(footer, summary_crc);
  emit(summary);
  emit(footer);
  emit(std::string(kMagic, sizeof kMagic));
  out_.close();
  if (!out_) throw InvalidArgument(path_ + ": cannot finish the MCAP file");
}

}  // namespace safeteleop::io
