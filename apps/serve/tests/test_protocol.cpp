// The page's messages are validated strictly: every malformed, mistyped, out-of-range, unknown or
// oversized message is rejected with a reason; valid ones parse to what they say.
#include <string>

#include <gtest/gtest.h>

#include "protocol.hpp"

namespace safeteleop::serve {
namespace {

std::string reject_reason(const std::string& text) {
  ClientMessage m;
  std::string error;
  EXPECT_FALSE(parse_client_message(text, m, error)) << text;
  EXPECT_FALSE(error.empty()) << text;
  EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
  return error;
}

ClientMessage accept(const std::string& text) {
  ClientMessage m;
  std::string error;
  EXPECT_TRUE(parse_client_message(text, m, error)) << text << ": " << error;
  return m;
}

TEST(Protocol, ValidMessages) {
  ClientMessage m = accept(R"({"type":"input","h":[1,-0.5,0],"seq":7,"source":"gamepad","stop":true})");
  EXPECT_EQ(m.type, ClientMessage::Type::input);
  EXPECT_EQ(m.h, Vec3(1.0, -0.5, 0.0));
  EXPECT_EQ(m.seq, 7u);
  EXPECT_EQ(m.source, InputSource::gamepad);
  EXPECT_TRUE(m.stop);
  m = accept(R"({"type":"input","h":[0,0,0],"seq":0})");
  EXPECT_EQ(m.source, InputSource::keyboard);
  EXPECT_EQ(accept(R"({"type":"method","method":"svm"})").method, assist::Method::svm);
  EXPECT_EQ(accept(R"({"type":"method","method":"guarded"})").method, assist::Method::guarded);
  EXPECT_TRUE(accept(R"({"type":"pause","paused":true})").paused);
  EXPECT_EQ(accept(R"({"type":"reset"})").type, ClientMessage::Type::reset);
  EXPECT_EQ(accept(R"({"type":"load","scenario":"ch4-fig4.4-side-obstacles"})").scenario,
            "ch4-fig4.4-side-obstacles");
  EXPECT_EQ(accept(R"({"type":"mapping","mapping":"rate"})").mapping, Mapping::rate);
  EXPECT_EQ(accept(R"({"type":"save"})").type, ClientMessage::Type::save);
}

TEST(Protocol, RejectsMalformedJson) {
  EXPECT_EQ(reject_reason("{"), "malformed JSON");
  EXPECT_EQ(reject_reason(""), "malformed JSON");
  EXPECT_EQ(reject_reason("\xff\xfe"), "malformed JSON");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[1,2,)"), "malformed JSON");
  EXPECT_EQ(reject_reason("[1,2,3]"), "not a JSON object");
  EXPECT_EQ(reject_reason("42"), "not a JSON object");
}

TEST(Protocol, RejectsWrongTypesAndValues) {
  EXPECT_EQ(reject_reason(R"({"h":[0,0,0]})"), "missing key 'type'");
  EXPECT_EQ(reject_reason(R"({"type":5})"), "type: must be a string");
  EXPECT_EQ(reject_reason(R"({"type":"fly"})"), "unknown type 'fly'");
  EXPECT_EQ(reject_reason(R"({"type":"input","seq":1})"), "missing key 'h'");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0],"seq":1})"), "h: must be an array of 3 numbers");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,"a",0],"seq":1})"), "h[1]: must be a number");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0,1.5],"seq":1})"), "h[2]: must be in [-1, 1]");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[1e999,0,0],"seq":1})"), "malformed JSON");  // overflows
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0,0],"seq":-1})"), "seq: must be a non-negative integer");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0,0],"seq":1.5})"),
            "seq: must be a non-negative integer");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0,0],"seq":1,"source":"mouse"})"),
            "source: must be keyboard or gamepad");
  EXPECT_EQ(reject_reason(R"({"type":"input","h":[0,0,0],"seq":1,"boost":true})"), "unknown key 'boost'");
  EXPECT_EQ(reject_reason(R"({"type":"method","method":"magic"})"), "method: unknown method 'magic'");
  EXPECT_EQ(reject_reason(R"({"type":"pause","paused":"yes"})"), "paused: must be true or false");
  EXPECT_EQ(reject_reason(R"({"type":"mapping","mapping":"joystick"})"),
            "mapping: must be velocity, rate or position");
}

TEST(Protocol, ScenarioIsANameNeverAPath) {
  for (const char* name : {"../../etc/passwd", "/etc/passwd", "a/b", ".hidden", "", "a b", "a\\b"}) {
    EXPECT_EQ(reject_reason(std::string(R"({"type":"load","scenario":")") + name + "\"}"),
              "scenario: not a scenario name")
        << name;
  }
  EXPECT_FALSE(valid_scenario_name(std::string(65, 'a')));
  EXPECT_TRUE(valid_scenario_name("default"));
}

TEST(Protocol, RejectsOversizedMessages) {
  const std::string big = R"({"type":"reset","pad":")" + std::string(kMaxClientMessageBytes, 'x') + "\"}";
  const std::string reason = reject_reason(big);
  EXPECT_NE(reason.find("limit 4096"), std::string::npos) << reason;
}

}  // namespace
}  // namespace safeteleop::serve
