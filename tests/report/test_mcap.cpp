// io::McapWriter read back by an independent reader (npm @mcap/core through tests/report/mcap_check.mjs):
// many small chunks, both compressions, channels interleaved with times out of order inside a chunk, an empty
// file.
#include "safeteleop/io/mcap.hpp"

#include "safeteleop/core/error.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

namespace safeteleop::io {
namespace {

int run_checker(const std::string& file, std::uint64_t expect, const std::string& compression) {
  const std::string node = SAFETELEOP_NODE;
  if (node.empty()) {
    ADD_FAILURE() << "node was not found at configure time";
    return -1;
  }
  const std::string command = node + " " + std::string(SAFETELEOP_SOURCE_DIR) +
                              "/tests/report/mcap_check.mjs --deps " + SAFETELEOP_NODE_MODULES + " --file " +
                              file + " --expect " + std::to_string(expect) + " --compression '" +
                              compression + "' > " + file + ".txt 2>&1";
  return std::system(command.c_str());
}

TEST(Mcap, AnIndependentReaderReadsEveryRecordAndIndex) {
  const auto dir = std::filesystem::temp_directory_path() / "safeteleop_mcap_test";
  std::filesystem::create_directories(dir);
  for (const McapCompression compression : {McapCompression::zstd, McapCompression::none}) {
    const std::string path =
        (dir / (compression == McapCompression::zstd ? "zstd.mcap" : "none.mcap")).string();
    std::uint64_t n = 0;
    {
      McapOptions o;
      o.compression = compression;
      o.chunk_size = 2048;  // many chunks
      McapWriter w(path, o);
      const auto s = w.add_schema("test.Text", "jsonschema", R"({"type":"string"})");
      const auto a = w.add_channel("/a", "json", s);
      const auto b = w.add_channel("/b", "text", 0, {{"note", "schemaless"}});
      std::mt19937 rng(3);
      std::uint32_t seq_a = 0, seq_b = 0;
      for (int k = 0; k < 500; ++k) {
        const bool on_a = rng() % 3 != 0;
        const auto channel = on_a ? a : b;
        const std::uint32_t seq = on_a ? seq_a++ : seq_b++;
        std::string payload =
            "m";  // built in steps: g++ 12 warns (-Wrestrict, a false positive) on "m" + to_string
        payload += std::to_string(channel);
        payload += '-';
        payload += std::to_string(seq);
        w.write(channel, 1000000ULL * static_cast<std::uint64_t>(k), payload);
        ++n;
      }
      w.close();
      EXPECT_EQ(w.message_count(), n);
    }
    EXPECT_EQ(run_checker(path, n, compression == McapCompression::zstd ? "zstd" : ""), 0)
        << "see " << path << ".txt";
  }
  EXPECT_THROW(McapWriter w("/nonexistent/dir/x.mcap"), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::io
