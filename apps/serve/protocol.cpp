// Validation of the page's messages: see protocol.hpp.
#include "protocol.hpp"

#include <cmath>
#include <initializer_list>

#include <nlohmann/json.hpp>

#include "safeteleop/io/scenario.hpp"

namespace safeteleop::serve {

using nlohmann::json;

const char* to_string(InputSource source) noexcept {
  return source == InputSource::gamepad ? "gamepad" : "keyboard";
}
const char* to_string(Mapping mapping) noexcept {
  return mapping == Mapping::position ? "position" : "velocity";
}

bool valid_scenario_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > 64 || name.front() == '.') return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

namespace {

struct Reject {
  std::string reason;
};

void only_keys(const json& j, std::initializer_list<std::string_view> allowed) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (std::string_view a : allowed) known = known || it.key() == a;
    if (!known) throw Reject{"unknown key '" + it.key() + "'"};
  }
}

const json& required(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw Reject{std::string("missing key '") + key + "'"};
  return *it;
}

std::string string_field(const json& j, const char* key) {
  const json& v = required(j, key);
  if (!v.is_string()) throw Reject{std::string(key) + ": must be a string"};
  return v.get<std::string>();
}

bool bool_field(const json& j, const char* key) {
  const json& v = required(j, key);
  if (!v.is_boolean()) throw Reject{std::string(key) + ": must be true or false"};
  return v.get<bool>();
}

}  // namespace

bool parse_client_message(std::string_view text, ClientMessage& out, std::string& error) {
  if (text.size() > kMaxClientMessageBytes) {
    error = "message of " + std::to_string(text.size()) + " bytes (limit " +
            std::to_string(kMaxClientMessageBytes) + ")";
    return false;
  }
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    error = "malformed JSON";
    return false;
  }
  try {
    if (!j.is_object()) throw Reject{"not a JSON object"};
    const std::string type = string_field(j, "type");
    ClientMessage m;
    if (type == "input") {
      only_keys(j, {"type", "h", "seq", "source", "stop"});
      m.type = ClientMessage::Type::input;
      const json& h = required(j, "h");
      if (!h.is_array() || h.size() != 3) throw Reject{"h: must be an array of 3 numbers"};
      for (int i = 0; i < 3; ++i) {
        const json& hi = h[static_cast<std::size_t>(i)];
        if (!hi.is_number()) throw Reject{"h[" + std::to_string(i) + "]: must be a number"};
        const double v = hi.get<double>();
        if (!std::isfinite(v) || v < -1.0 || v > 1.0)
          throw Reject{"h[" + std::to_string(i) + "]: must be in [-1, 1]"};
        m.h(i) = v;
      }
      const json& seq = required(j, "seq");
      if (!seq.is_number_unsigned() && !(seq.is_number_integer() && seq.get<std::int64_t>() >= 0))
        throw Reject{"seq: must be a non-negative integer"};
      m.seq = seq.get<std::uint64_t>();
      if (j.contains("source")) {
        const std::string s = string_field(j, "source");
        if (s == "keyboard") {
          m.source = InputSource::keyboard;
        } else if (s == "gamepad") {
          m.source = InputSource::gamepad;
        } else {
          throw Reject{"source: must be keyboard or gamepad"};
        }
      }
      if (j.contains("stop")) m.stop = bool_field(j, "stop");
    } else if (type == "method") {
      only_keys(j, {"type", "method"});
      m.type = ClientMessage::Type::method;
      const std::string name = string_field(j, "method");
      bool found = false;
      for (const assist::Method method : assist::kAllMethods) {
        if (name == assist::to_string(method)) {
          m.method = method;
          found = true;
        }
      }
      if (!found) throw Reject{"method: unknown method '" + name.substr(0, 32) + "'"};
    } else if (type == "pause") {
      only_keys(j, {"type", "paused"});
      m.type = ClientMessage::Type::pause;
      m.paused = bool_field(j, "paused");
    } else if (type == "reset") {
      only_keys(j, {"type"});
      m.type = ClientMessage::Type::reset;
    } else if (type == "load") {
      only_keys(j, {"type", "scenario"});
      m.type = ClientMessage::Type::load;
      m.scenario = string_field(j, "scenario");
      if (!valid_scenario_name(m.scenario)) throw Reject{"scenario: not a scenario name"};
    } else if (type == "mapping") {
      only_keys(j, {"type", "mapping"});
      m.type = ClientMessage::Type::mapping;
      const std::string s = string_field(j, "mapping");
      if (s == "velocity") {
        m.mapping = Mapping::velocity;
      } else if (s == "rate") {
        m.mapping = Mapping::rate;
      } else if (s == "position") {
        m.mapping = Mapping::position;
      } else {
        throw Reject{"mapping: must be velocity, rate or position"};
      }
    } else if (type == "save") {
      only_keys(j, {"type"});
      m.type = ClientMessage::Type::save;
    } else {
      throw Reject{"unknown type '" + type.substr(0, 32) + "'"};
    }
    out = std::move(m);
    return true;
  } catch (const Reject& r) {
    error = r.reason;
  } catch (const json::exception& e) {
    error = std::string("bad value: ") + e.what();
  }
  return false;
}

}  // namespace safeteleop::serve
