// Regression: every collision the safety campaign found for a guaranteed method inside the proof's scope
// (docs/safety.md, docs/safety-findings/) is flown again from its replay file and must stay clear.
// All three were `guarded` and came from the 7b rung of the fallback ladder reusing a stale region
// (fixed: the previous region is reused only when it is one cycle old, shifted by one step).
#include <gtest/gtest.h>

#include <string>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

TEST(SafetyFindings, InScopeCollisionsOfGuaranteedMethodsStayFixed) {
  const std::string dir = std::string(SAFETELEOP_SOURCE_DIR) + "/docs/safety-findings/";
  for (const char* file : {"c1-i1538-gap_narrow-guarded.yaml", "c1-i5827-gap_wide-guarded.yaml",
                           "c2026-i236-pillar_forest-guarded.yaml"}) {
    const io::Scenario s = io::load_scenario(dir + file);
    RunOptions o;
    o.record_timing = false;
    const RunOutput out = run_scenario(s, o);
    EXPECT_FALSE(out.summary.collided) << file << " min clearance " << out.summary.min_clearance_m;
    EXPECT_GT(out.summary.min_clearance_m, 0.0) << file;
  }
}

}  // namespace
}  // namespace safeteleop::flight
