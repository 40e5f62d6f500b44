// Replays the committed fuzz corpus and every crash input found by the fuzzers (fuzz/regressions/<target>/)
// through the same property functions the libFuzzer targets check (fuzz/fuzz_targets.hpp), in the normal
// (sanitizer) test build: a fixed crash stays fixed.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../../fuzz/fuzz_targets.hpp"

namespace safeteleop::fuzz {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> inputs(const std::string& target) {
  std::vector<fs::path> files;
  for (const char* dir : {"corpus", "regressions"}) {
    const fs::path d = fs::path(SAFETELEOP_SOURCE_DIR) / "fuzz" / dir / target;
    if (!fs::exists(d)) continue;
    for (const auto& e : fs::directory_iterator(d)) {
      if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(CampaignFuzz, ScenarioParserCorpusAndRegressions) {
  const auto files = inputs("scenario_parser");
  ASSERT_GE(files.size(), 10u);
  int accepted = 0;
  for (const fs::path& f : files) {
    const auto b = bytes_of(f);
    EXPECT_EQ(scenario_parser(b.data(), b.size()), "") << f;
    try {
      (void)io::parse_scenario(std::string(b.begin(), b.end()));
      ++accepted;
    } catch (const InvalidArgument&) {
    }
  }
  EXPECT_GE(accepted, 10) << "the corpus holds valid scenarios";
}

TEST(CampaignFuzz, AssistantStepCorpusAndRegressions) {
  const auto files = inputs("assistant_step");
  ASSERT_GE(files.size(), 10u);
  for (const fs::path& f : files) {
    const auto b = bytes_of(f);
    EXPECT_EQ(assistant_step(b.data(), b.size()), "") << f;
  }
}

TEST(CampaignFuzz, AssistantStepPooledAssistantAnswersAsAFreshOne) {
  // The fuzz target keeps one assistant per method (clear_obstacles() + reset() between inputs); every
  // input, replayed in the corpus order after all the others, must give bit for bit the results of an
  // assistant built for it alone, or a finding of the fuzzer would not reproduce.
  const auto files = inputs("assistant_step");
  int compared = 0;
  for (const fs::path& f : files) {
    const auto b = bytes_of(f);
    std::vector<assist::Result> pooled, fresh;
    EXPECT_EQ(assistant_step(b.data(), b.size(), &pooled), "") << f;
    EXPECT_EQ(assistant_step_fresh(b.data(), b.size(), &fresh), "") << f;
    ASSERT_EQ(pooled.size(), fresh.size()) << f;
    for (std::size_t k = 0; k < pooled.size(); ++k) {
      const bool same =
          std::memcmp(pooled[k].a_assisted.data(), fresh[k].a_assisted.data(), 3 * sizeof(double)) == 0;
      EXPECT_TRUE(same) << f << " cycle " << k << ": " << pooled[k].a_assisted.transpose() << " vs "
                        << fresh[k].a_assisted.transpose();
      EXPECT_EQ(pooled[k].status, fresh[k].status) << f << " cycle " << k;
      EXPECT_EQ(pooled[k].notes, fresh[k].notes) << f << " cycle " << k;
      ++compared;
    }
  }
  EXPECT_GE(compared, 50);
}

TEST(CampaignFuzz, PropertiesCatchViolations) {
  // a valid scenario passes; the empty input is rejected with InvalidArgument (not a violation)
  const std::string ok =
      "name: a\nduration: 1\nvehicle: { initial: { position: [0, 0, 1] } }\n"
      "operator: { model: constant, constant: [1, 0, 0] }\n";
  EXPECT_EQ(scenario_parser(reinterpret_cast<const std::uint8_t*>(ok.data()), ok.size()), "");
  EXPECT_EQ(scenario_parser(nullptr, 0), "");
  // every method decodes and steps
  for (std::uint8_t m = 0; m < 7; ++m) {
    const std::uint8_t in[] = {m, 1, 10, 3, 3, 3, 3, 3, 3, 2, 1, 0, 4, 0, 1, 0, 0, 0};
    EXPECT_EQ(assistant_step(in, sizeof in), "");
  }
}

}  // namespace
}  // namespace safeteleop::fuzz
