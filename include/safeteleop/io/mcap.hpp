#pragma once
// MCAP files (https://mcap.dev/spec, format version 0): the log format Foxglove, Lichtblick and `ros2 bag`
// read. No MCAP writer is packaged for Debian, so this is one, written to the specification: chunked
// (zstd-compressed, or uncompressed), with a message index per channel after every chunk, a summary section
// (schemas, channels, statistics, chunk indexes), summary offsets, and the data-section and summary CRCs
// (CRC-32, zlib's). tests/report checks every file it writes with an independent reader (npm @mcap/core: the
// indexed reader, and the streaming reader with CRC validation).
//
//   io::McapWriter w(path, {.profile = "ros2"});
//   const auto schema = w.add_schema("foxglove.SceneUpdate", "jsonschema", schema_text);
//   const auto channel = w.add_channel("/scene", "json", schema);
//   w.write(channel, t_ns, payload);
//   w.close();  // summary, footer; also done by the destructor (errors then are swallowed)
// Setup and I/O errors throw InvalidArgument naming the path. Times are nanoseconds (log time = publish
// time).

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace safeteleop::io {

enum class McapCompression : std::uint8_t { none, zstd };

struct McapOptions {
  std::string profile;  ///< "" (none) or "ros2" (the ROS 2 profile: ros2msg schemas, cdr messages)
  std::string library = "safeteleop";
  McapCompression compression = McapCompression::zstd;
  std::size_t chunk_size = 1 << 20;  ///< uncompressed bytes of records per chunk before it is written
  int zstd_level = 3;
};

class McapWriter {
 public:
  McapWriter(const std::string& path, McapOptions options = {});
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// A schema (encoding: "jsonschema", "ros2msg", "protobuf", ...); returns its id (>= 1).
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel (message_encoding: "json", "cdr", ...); schema 0 = schemaless. Returns its id.
  std::uint16_t add_channel(std::string_view topic, std::string_view message_encoding,
                            std::uint16_t schema_id, const std::map<std::string, std::string>& metadata = {});
  /// One message at log (and publish) time `time_ns`.
  void write(std::uint16_t channel_id, std::uint64_t time_ns, std::string_view data);
  /// Writes the last chunk, the summary and the footer; the file is complete afterwards.
  void close();

  [[nodiscard]] std::uint64_t message_count() const noexcept { return message_count_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length, index_length, compressed_size, uncompressed_size;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void flush_chunk();
  void emit(const std::string& bytes);  // to the file, through the data-section CRC

  std::string path_;
  McapOptions options_;
  std::ofstream out_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;
  std::vector<std::string> schema_records_;
  std::vector<std::string> channel_records_;
  std::map<std::uint16_t, std::uint16_t> channel_schema_;
  // the open chunk
  std::string chunk_records_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_empty_ = true;
  std::vector<ChunkIndex> chunks_;
  // statistics
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
};

}  // namespace safeteleop::io
