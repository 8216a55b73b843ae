// Exception types and the per-call argument checks of the throwing API.
//
// The real-time functions never throw; they return a gtc::Status. The checks
// below are for the throwing side (Python bindings, setup code): each message
// names the argument, what was expected and what was given.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gtc {

// a robot description that cannot be turned into a model (bad XML, floating
// base, unsupported joint, unknown joint or frame name)
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// a model file that does not exist or cannot be read
class FileNotFound : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// every input of a call is finite but its result is not (an overflow):
// Status::kNonFiniteResult on the throwing side
class NonFiniteResult : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace check {

inline void size(const char* name, Eigen::Index got, Eigen::Index expected) {
  if (got != expected) {
    std::ostringstream os;
    os << name << ": expected shape (" << expected << ",), got (" << got << ",)";
    throw std::invalid_argument(os.str());
  }
}

template <typename Derived>
void finite(const char* name, const Eigen::MatrixBase<Derived>& x) {
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double v = x(i);
    if (!std::isfinite(v)) {
      std::ostringstream os;
      os << name << "[" << i << "]: expected a finite value, got " << v;
      throw std::invalid_argument(os.str());
    }
  }
}

template <typename Derived>
void vector(const char* name, const Eigen::MatrixBase<Derived>& x, Eigen::Index expected) {
  size(name, x.size(), expected);
  finite(name, x);
}

// the message of a non-finite result from finite inputs: the call, the first
// non-finite entry of its output and the input of largest magnitude; inputs
// is a range of (name, pointer to a vector)
template <typename Out, typename Inputs>
std::string nonFiniteResultMessage(const char* call, const char* out_name,
                                   const Eigen::MatrixBase<Out>& out, const Inputs& inputs) {
  std::ostringstream os;
  os << call << ": the result is not finite although every input is";
  bool found = false;
  for (Eigen::Index j = 0; j < out.cols() && !found; ++j)
    for (Eigen::Index i = 0; i < out.rows() && !found; ++i)
      if (!std::isfinite(out(i, j))) {
        os << " (" << out_name << "[" << i;
        if (out.cols() > 1) os << ", " << j;
        os << "] = " << out(i, j) << ")";
        found = true;
      }
  const char* big_name = nullptr;
  Eigen::Index big_index = 0;
  double big = -1.0, big_value = 0.0;
  for (const auto& [name, x] : inputs)
    for (Eigen::Index i = 0; i < x->size(); ++i)
      if (std::abs((*x)[i]) > big) {
        big = std::abs((*x)[i]);
        big_value = (*x)[i];
        big_name = name;
        big_index = i;
      }
  if (big_name) os << "; the largest input is " << big_name << "[" << big_index << "] = " << big_value;
  os << ": an overflow, check the magnitudes of the inputs and gains";
  return os.str();
}

// a number as a message shows it, as Python's repr does: the fewest significant
// digits that read back as the same double (999.9999 stays 999.9999, not the
// 1000 of six digits), in fixed notation for exponents in [-4, 16)
inline std::string repr(double v) {
  if (!std::isfinite(v) || v == 0.0) {
    std::ostringstream os;
    os << v;
    return os.str();
  }
  char buf[64];
  int digits = 1;
  for (; digits < 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  const int exponent = std::atoi(std::strchr(buf, 'e') + 1);
  if (exponent >= -4 && exponent < 16)
    std::snprintf(buf, sizeof buf, "%.*f", std::max(digits - 1 - exponent, 0), v);
  return buf;
}

}  // namespace check
}  // namespace gtc
