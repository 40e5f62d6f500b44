// Every shipped scenario without a `sensor:` section flies exactly as before the section existed (issue 19):
// a digest (FNV-1a 64 over the bytes of every logged double and integer) of each scenario's log, timing off,
// for the scenario's own method, against the digests of the code before the `sensor:` section (commit
// 711ea21, recorded with this very test). A change of any logged bit of any row changes the digest.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdint>
#include <cstring>
#include <string>

#include "safeteleop/flight/flight.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  void d(double x) { bytes(&x, sizeof x); }
  void v(const Vec3& x) {
    for (int i = 0; i < 3; ++i) d(x(i));
  }
};

std::uint64_t log_digest(const std::string& file) {
  const io::Scenario s = io::load_scenario(std::string(SAFETELEOP_SOURCE_DIR) + "/scenarios/" + file);
  FlightOptions o;
  o.record_timing = false;
  Flight f(s, o);
  while (!f.finished()) (void)f.step_cycle();
  Fnv fnv;
  for (const io::LogRow& r : f.log()) {
    fnv.d(r.t);
    fnv.v(r.state.p_W);
    fnv.v(r.state.v_W);
    fnv.v(r.a_operator);
    fnv.v(r.a_assisted);
    const int status = static_cast<int>(r.status);
    fnv.bytes(&status, sizeof status);
    fnv.d(r.clearance);
    fnv.d(r.clearance_min);
    fnv.bytes(&r.active_obstacles, sizeof r.active_obstacles);
  }
  const std::uint64_t rows = f.log().size();
  fnv.bytes(&rows, sizeof rows);
  return fnv.h;
}

struct Golden {
  const char* file;
  std::uint64_t digest;
};

class LogGolden : public ::testing::TestWithParam<Golden> {};

TEST_P(LogGolden, AScenarioWithoutASensorSectionFliesBitForBitAsBefore) {
  const std::uint64_t got = log_digest(GetParam().file);
  EXPECT_EQ(got, GetParam().digest) << GetParam().file << ": 0x" << std::hex << got;
}

INSTANTIATE_TEST_SUITE_P(
    ShippedScenarios, LogGolden,
    ::testing::Values(Golden{"ch4-fig4.4-side-obstacles.yaml", 0x300936c3df5453f7ull},
                      Golden{"ch4-fig4.7-three-obstacles.yaml", 0xe67f593033443459ull},
                      Golden{"ch5-fig5.4-two-pairs.yaml", 0x5209aee2305f9b4aull},
                      Golden{"ch5-fig5.6-two-pairs-blocked.yaml", 0x8243f80d49e40cc1ull},
                      Golden{"ch6-fig6.2-disturbance.yaml", 0xcce91e76a28aa86full},
                      Golden{"ch6-fig6.4-uncertain-obstacles.yaml", 0x144e028f473dc24bull},
                      Golden{"ch7-fig7.2-side-obstacles.yaml", 0xd0d3ec7c5dc4d0c5ull},
                      Golden{"ch7-fig7.4-blocking-obstacle.yaml", 0xa874377cc710c4b5ull},
                      Golden{"ch7-fig7.6-tube-two-pairs.yaml", 0x1a7834874f30a6b9ull},
                      Golden{"ch7-fig7.8-tube-three-blocking.yaml", 0xb3ed8420e28e622bull},
                      Golden{"default.yaml", 0x723395d8c8c17165ull},
                      Golden{"bridge/wall.yaml", 0x4bc1ac5076c6bf42ull}),
    [](const auto& info) {
      std::string name = info.param.file;
      for (char& c : name) {
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      }
      return name;
    });

}  // namespace
}  // namespace safeteleop::flight
