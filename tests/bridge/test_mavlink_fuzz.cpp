// Replays the committed corpus and crash inputs of fuzz_mavlink_parser
// (fuzz/corpus|regressions/mavlink_parser/) through its property (fuzz/fuzz_mavlink.hpp), plus seeded random
// and mutated datagrams, in the test build.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "../../fuzz/fuzz_mavlink.hpp"

namespace safeteleop::fuzz {
namespace {

namespace fs = std::filesystem;

std::vector<std::vector<std::uint8_t>> inputs() {
  std::vector<std::vector<std::uint8_t>> all;
  for (const char* dir : {"corpus", "regressions"}) {
    const fs::path d = fs::path(SAFETELEOP_SOURCE_DIR) / "fuzz" / dir / "mavlink_parser";
    if (!fs::exists(d)) continue;
    for (const auto& e : fs::directory_iterator(d)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path(), std::ios::binary);
      all.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  }
  return all;
}

TEST(MavlinkFuzz, CorpusRegressionsAndMutations) {
  const auto files = inputs();
  ASSERT_GE(files.size(), 9U);
  std::mt19937 rng(42);
  std::size_t delivered = 0;
  for (const auto& b : files) {
    ASSERT_EQ(mavlink_parser(b.data(), b.size()), "");
    bridge::mavlink::Parser p;
    p.parse_datagram(b, [&](const bridge::mavlink::Frame&) { ++delivered; });
    // Mutations: flipped bytes, cut tails, inserted noise.
    for (int k = 0; k < 300; ++k) {
      std::vector<std::uint8_t> m = b;
      std::uniform_int_distribution<std::size_t> at(0, m.empty() ? 0 : m.size() - 1);
      switch (k % 3) {
        case 0:
          if (!m.empty()) m[at(rng)] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
          break;
        case 1:
          m.resize(at(rng));
          break;
        default:
          m.insert(m.begin() + static_cast<std::ptrdiff_t>(m.empty() ? 0 : at(rng)),
                   static_cast<std::uint8_t>(rng()));
          break;
      }
      ASSERT_EQ(mavlink_parser(m.data(), m.size()), "");
    }
  }
  EXPECT_GE(delivered, 16U) << "the corpus holds valid frames";
  for (int k = 0; k < 2000; ++k) {  // random datagrams, half of them starting with the magic byte
    std::vector<std::uint8_t> m(rng() % 300);
    for (auto& x : m) x = static_cast<std::uint8_t>(rng());
    if (!m.empty() && k % 2 == 0) m[0] = bridge::mavlink::kMagicV2;
    ASSERT_EQ(mavlink_parser(m.data(), m.size()), "");
  }
}

}  // namespace
}  // namespace safeteleop::fuzz
