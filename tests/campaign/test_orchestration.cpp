// campaign::run / campaign::merge (campaign/campaign.hpp): the outputs of a run do not depend on the thread
// count, merged shards give exactly the unsharded runs.jsonl and table.json, the progress callback ends
// with one final call, and bad settings throw before anything runs.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "safeteleop/campaign/campaign.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/io/files.hpp"

namespace safeteleop::campaign {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("safeteleop_campaign_" + name);
  fs::remove_all(dir);
  return dir;
}

RunSettings small() {
  RunSettings s;
  s.options.seed = 7;
  s.options.runs = 6;
  s.options.methods = {assist::Method::none, assist::Method::guarded};
  s.options.duration = 1.0;
  s.options.record_timing = false;
  s.threads = 1;
  s.progress_interval_s = 0.01;
  return s;
}

std::string read(const fs::path& p) { return io::read_text_file(p.string()); }

TEST(CampaignRun, OutputsDoNotDependOnThreadsAndShardsMergeExactly) {
  const fs::path one = fresh_dir("one"), two = fresh_dir("two");
  std::vector<Progress> calls;
  const Result r1 = run(small(), one, [&](const Progress& p) { calls.push_back(p); });
  ASSERT_EQ(r1.records.size(), 12u);
  EXPECT_EQ(r1.errors, 0);
  EXPECT_EQ(r1.scenarios, 6u);
  ASSERT_FALSE(calls.empty());
  EXPECT_TRUE(calls.back().final);
  EXPECT_EQ(calls.back().done, 6u);
  EXPECT_EQ(calls.back().total, 6u);
  for (std::size_t i = 0; i + 1 < calls.size(); ++i) EXPECT_FALSE(calls[i].final);
  for (const char* f : {"runs.jsonl", "table.json", "table.md", "campaign.json"})
    EXPECT_TRUE(fs::exists(one / f)) << f;
  EXPECT_EQ(read(one / "table.md"), r1.markdown);

  RunSettings threaded = small();
  threaded.threads = 2;
  const Result r2 = run(threaded, two);
  EXPECT_EQ(read(one / "runs.jsonl"), read(two / "runs.jsonl"));
  EXPECT_EQ(read(one / "table.json"), read(two / "table.json"));

  std::vector<fs::path> shards;
  for (std::int64_t i = 0; i < 2; ++i) {
    RunSettings s = small();
    s.shard = {i, 2};
    shards.push_back(fresh_dir("shard" + std::to_string(i)));
    const Result r = run(s, shards.back());
    EXPECT_EQ(r.scenarios, 3u);
  }
  const fs::path merged = fresh_dir("merged");
  const Result m = merge(shards, merged);
  EXPECT_EQ(m.records.size(), 12u);
  EXPECT_EQ(read(merged / "runs.jsonl"), read(one / "runs.jsonl"));
  EXPECT_EQ(read(merged / "table.json"), read(one / "table.json"));
}

TEST(CampaignRun, BadSettingsThrowBeforeRunning) {
  RunSettings s = small();
  s.shard = {2, 2};
  const fs::path dir = fresh_dir("bad");
  EXPECT_THROW((void)run(s, dir), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_THROW((void)parse_shard("1/1"), InvalidArgument);
  EXPECT_THROW((void)parse_shard("a/2"), InvalidArgument);
  const Shard ok = parse_shard("1/3");
  EXPECT_EQ(ok.index, 1);
  EXPECT_EQ(ok.count, 3);
  EXPECT_EQ(ok.to_string(), "1/3");
  EXPECT_THROW((void)merge({fresh_dir("missing")}, fresh_dir("merged_missing")), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::campaign
