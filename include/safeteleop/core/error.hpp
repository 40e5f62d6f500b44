#pragma once
// Error channel for setup and file loading: exceptions that name the bad field and value.
// The real-time path never throws; it returns a status enum instead.

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace safeteleop {

/// Thrown by constructors, validators and loaders. what() names the field and the value.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

namespace detail {
template <typename T>
std::string to_text(const T& value) {
  std::ostringstream os;
  os.precision(17);
  if constexpr (std::is_base_of_v<Eigen::DenseBase<T>, T>) {
    const Eigen::IOFormat fmt(Eigen::FullPrecision, Eigen::DontAlignCols, ", ", "; ", "", "", "[", "]");
    os << value.format(fmt);
  } else {
    os << value;
  }
  return os.str();
}
}  // namespace detail

/// Throws InvalidArgument("<field>: <message> (got <value>)") when `ok` is false.
template <typename T>
void require(bool ok, std::string_view field, std::string_view message, const T& value) {
  if (!ok) {
    throw InvalidArgument(std::string(field) + ": " + std::string(message) + " (got " +
                          detail::to_text(value) + ")");
  }
}

inline void require(bool ok, std::string_view field, std::string_view message) {
  if (!ok) throw InvalidArgument(std::string(field) + ": " + std::string(message));
}

/// Throws unless `value` is finite.
inline void require_finite(std::string_view field, double value) {
  require(std::isfinite(value), field, "must be finite", value);
}

/// Throws unless every coefficient of `m` is finite; the message names the first bad entry.
template <typename Derived>
void require_finite(std::string_view field, const Eigen::DenseBase<Derived>& m) {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (!std::isfinite(m(i, j))) {
        std::ostringstream os;
        os << field;
        if (m.cols() == 1) {
          os << '[' << i << ']';
        } else {
          os << '(' << i << ", " << j << ')';
        }
        os << ": must be finite (got " << m(i, j) << ')';
        throw InvalidArgument(os.str());
      }
    }
  }
}

}  // namespace safeteleop
