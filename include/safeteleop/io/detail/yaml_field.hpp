#pragma once
// The YAML reading of every file format (scenario.cpp, and the bridge's configuration above io): a value node
// with its key path (Field), a map whose keys are checked against an allowed list (MapField), and the one
// error form of every file, "<source>:<line>:<column>: <key path>: <what is wrong> (got <value>)". Not a
// stable API: used by the formats of this project only.

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Eigenvalues>

#include "safeteleop/core/error.hpp"
#include "safeteleop/core/types.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::io::yaml {

template <typename E>
struct NameEntry {
  std::string_view name;
  E value;
};

using Keys = std::vector<std::string_view>;

struct Context {
  std::string source;
};

inline std::string location(const Context& ctx, const YAML::Mark& mark) {
  if (mark.is_null() || mark.line < 0) return ctx.source + ": ";
  return ctx.source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1) + ": ";
}

[[noreturn]] inline void fail_text(const Context& ctx, const YAML::Mark& mark, const std::string& text) {
  throw InvalidArgument(location(ctx, mark) + text);
}

[[noreturn]] inline void fail(const Context& ctx, const YAML::Mark& mark, const std::string& path,
                              const std::string& message, const std::string& got = {}) {
  fail_text(ctx, mark, path + ": " + message + (got.empty() ? std::string() : " (got " + got + ")"));
}

/// Short one-line rendering of a node for "(got ...)".
inline std::string show(const YAML::Node& node) {
  std::string text;
  if (!node.IsDefined() || node.IsNull()) {
    text = "null";
  } else if (node.IsScalar()) {
    text = node.Scalar();
    if (text.empty()) text = "\"\"";
  } else {
    YAML::Emitter out;
    out << YAML::Flow << node;
    text = out.good() ? std::string(out.c_str()) : std::string("<unprintable>");
  }
  std::replace(text.begin(), text.end(), '\n', ' ');
  if (text.size() > 80) text = text.substr(0, 77) + "...";
  return text;
}

inline std::string kind_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Scalar:
      return "a scalar";
    case YAML::NodeType::Null:
      return "null";
    case YAML::NodeType::Undefined:
      return "nothing";
  }
  return "?";
}

inline std::string fmt_double(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  std::array<char, 64> buf{};
  const auto result = std::to_chars(buf.data(), buf.data() + buf.size(), v);  // shortest round trip
  return std::string(buf.data(), result.ptr);
}

/// A value node together with its key path.
/// Copyable, not assignable: assigning a YAML::Node overwrites the node it refers to.
struct Field {
  const Context* ctx;
  YAML::Node node;
  std::string path;

  Field(const Context* context, YAML::Node value, std::string key_path)
      : ctx(context), node(std::move(value)), path(std::move(key_path)) {}
  Field(const Field&) = default;
  Field& operator=(const Field&) = delete;

  [[noreturn]] void fail(const std::string& message) const {
    yaml::fail(*ctx, node.Mark(), path, message, show(node));
  }
  [[noreturn]] void fail_no_value(const std::string& message) const {
    yaml::fail(*ctx, node.Mark(), path, message);
  }

  [[nodiscard]] Field at(std::size_t i) const { return {ctx, node[i], path + "[" + std::to_string(i) + "]"}; }
  void expect_sequence(std::size_t min_size,
                       std::size_t max_size = std::numeric_limits<std::size_t>::max()) const {
    if (!node.IsSequence()) fail("must be a list, not " + kind_name(node));
    if (node.size() < min_size || node.size() > max_size) {
      if (min_size == max_size) fail("must have exactly " + std::to_string(min_size) + " entries");
      fail("must have at least " + std::to_string(min_size) + " entries");
    }
  }

  [[nodiscard]] std::string as_string() const {
    if (!node.IsScalar()) fail("must be a string, not " + kind_name(node));
    if (!valid_utf8(node.Scalar()))
      fail_no_value("must be valid UTF-8 text (the file has a byte that is not)");
    return node.Scalar();
  }

  [[nodiscard]] double as_double() const {
    if (!node.IsScalar()) fail("must be a number, not " + kind_name(node));
    const std::string& text = node.Scalar();
    double value = 0.0;
    const char* first = text.data();
    const char* last = text.data() + text.size();
    if (first != last && *first == '+') ++first;
    const auto result = std::from_chars(first, last, value);
    if (result.ec == std::errc::result_out_of_range) fail("is out of range of a double");
    if (result.ec != std::errc() || result.ptr != last || first == last) {
      std::string lowered = text;
      std::transform(lowered.begin(), lowered.end(), lowered.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      // YAML spellings of the non-finite values: .nan, .inf, -.inf, .NaN, ...
      if (lowered.find("nan") != std::string::npos || lowered.find("inf") != std::string::npos) {
        fail("must be finite");
      }
      fail("must be a number");
    }
    if (!std::isfinite(value)) fail("must be finite");
    return value;
  }
  [[nodiscard]] double as_positive() const {
    const double v = as_double();
    if (!(v > 0.0)) fail("must be > 0");
    return v;
  }
  [[nodiscard]] double as_nonnegative() const {
    const double v = as_double();
    if (!(v >= 0.0)) fail("must be >= 0");
    return v;
  }
  [[nodiscard]] bool as_bool() const {
    if (!node.IsScalar()) fail("must be true or false, not " + kind_name(node));
    const std::string& text = node.Scalar();
    if (text == "true") return true;
    if (text == "false") return false;
    fail("must be true or false");
  }
  [[nodiscard]] std::uint64_t as_uint64() const {
    if (!node.IsScalar()) fail("must be a non-negative integer, not " + kind_name(node));
    const std::string& text = node.Scalar();
    std::uint64_t value = 0;
    const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
    if (result.ec != std::errc() || result.ptr != text.data() + text.size() || text.empty()) {
      fail("must be a non-negative integer below 2^64");
    }
    return value;
  }
  [[nodiscard]] int as_int(int min_value, int max_value) const {
    if (!node.IsScalar()) fail("must be an integer, not " + kind_name(node));
    const std::string& text = node.Scalar();
    long long value = 0;
    const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
    if (result.ec != std::errc() || result.ptr != text.data() + text.size() || text.empty()) {
      fail("must be an integer");
    }
    if (value < min_value || value > max_value) {
      fail("must be in [" + std::to_string(min_value) + ", " + std::to_string(max_value) + "]");
    }
    return static_cast<int>(value);
  }
  template <int N>
  [[nodiscard]] Vec<N> as_vec() const {
    expect_sequence(N, N);
    Vec<N> v;
    for (int i = 0; i < N; ++i) v(i) = at(static_cast<std::size_t>(i)).as_double();
    return v;
  }
  [[nodiscard]] Vec3 as_vec3() const { return as_vec<3>(); }
  [[nodiscard]] Vec3 as_nonnegative_vec3() const {
    const Vec3 v = as_vec3();
    for (int i = 0; i < 3; ++i) {
      if (!(v(i) >= 0.0)) at(static_cast<std::size_t>(i)).fail("must be >= 0");
    }
    return v;
  }
  /// A list of 3-vectors (points, waypoints).
  [[nodiscard]] std::vector<Vec3> as_points(std::size_t min_size) const {
    expect_sequence(min_size);
    std::vector<Vec3> points;
    points.reserve(node.size());
    for (std::size_t i = 0; i < node.size(); ++i) points.push_back(at(i).as_vec3());
    return points;
  }
  /// Symmetric PSD N x N shape: N diagonal numbers or an N x N list of rows.
  template <int N>
  [[nodiscard]] Mat<N, N> as_shape() const {
    if (!node.IsSequence() || node.size() != static_cast<std::size_t>(N)) {
      fail("must be " + std::to_string(N) + " diagonal numbers or a " + std::to_string(N) + "x" +
           std::to_string(N) + " matrix");
    }
    Mat<N, N> Q = Mat<N, N>::Zero();
    if (node[0].IsSequence()) {
      for (int i = 0; i < N; ++i) Q.row(i) = at(static_cast<std::size_t>(i)).template as_vec<N>().transpose();
    } else {
      for (int i = 0; i < N; ++i) {
        const Field entry = at(static_cast<std::size_t>(i));
        Q(i, i) = entry.as_double();
        if (Q(i, i) < 0.0) entry.fail("diagonal of a shape matrix must be >= 0");
      }
    }
    const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
    if ((Q - Q.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) fail("must be symmetric");
    const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(Q, Eigen::EigenvaluesOnly);
    if (eig.eigenvalues().minCoeff() < -1e-12 * scale) {
      fail("must be positive semi-definite (smallest eigenvalue " + fmt_double(eig.eigenvalues().minCoeff()) +
           ")");
    }
    return Q;
  }
  template <typename E, std::size_t K>
  [[nodiscard]] E as_enum(const std::array<NameEntry<E>, K>& table) const {
    const std::string text = as_string();
    for (const auto& entry : table) {
      if (entry.name == text) return entry.value;
    }
    Keys names;
    std::string list;
    for (const auto& entry : table) {
      names.push_back(entry.name);
      list += (list.empty() ? "" : " | ") + std::string(entry.name);
    }
    const std::string suggestion = closest_key(text, names);
    fail("must be one of " + list + (suggestion.empty() ? "" : " (did you mean '" + suggestion + "'?)"));
  }
};

/// A map whose keys are checked against an allowed list.
class MapField {
 public:
  MapField(const Field& field, Keys allowed) : field_(field), allowed_(std::move(allowed)) {
    if (!field_.node.IsMap()) field_.fail("must be a map, not " + kind_name(field_.node));
    std::vector<std::string> seen;
    for (auto it = field_.node.begin(); it != field_.node.end(); ++it) {
      const YAML::Node key = it->first;
      if (!key.IsScalar()) {
        yaml::fail(*field_.ctx, key.Mark(), field_.path.empty() ? "<root>" : field_.path,
                   "keys must be strings", show(key));
      }
      const std::string& name = key.Scalar();
      if (std::find(allowed_.begin(), allowed_.end(), name) == allowed_.end()) {
        const std::string suggestion = closest_key(name, allowed_);
        std::string list;
        for (const auto k : allowed_) list += (list.empty() ? "" : ", ") + std::string(k);
        yaml::fail(*field_.ctx, key.Mark(), sub(name),
                   "unknown key" +
                       (suggestion.empty() ? std::string() : " (did you mean '" + suggestion + "'?)") +
                       "; allowed here: " + list);
      }
      if (std::find(seen.begin(), seen.end(), name) != seen.end()) {
        yaml::fail(*field_.ctx, key.Mark(), sub(name), "duplicate key");
      }
      seen.push_back(name);
    }
  }

  [[nodiscard]] std::string sub(std::string_view key) const {
    return field_.path.empty() ? std::string(key) : field_.path + "." + std::string(key);
  }
  [[nodiscard]] bool has(std::string_view key) const {
    const YAML::Node& n = field_.node;
    return static_cast<bool>(n[std::string(key)]);
  }
  [[nodiscard]] std::optional<Field> optional(std::string_view key) const {
    const YAML::Node& n = field_.node;
    YAML::Node value = n[std::string(key)];
    if (!value) return std::nullopt;
    return Field{field_.ctx, value, sub(key)};
  }
  [[nodiscard]] Field required(std::string_view key) const {
    std::optional<Field> f = optional(key);
    if (!f) yaml::fail(*field_.ctx, field_.node.Mark(), sub(key), "missing required key");
    return *f;
  }
  [[nodiscard]] const Field& self() const noexcept { return field_; }

 private:
  Field field_;
  Keys allowed_;
};

}  // namespace safeteleop::io::yaml
