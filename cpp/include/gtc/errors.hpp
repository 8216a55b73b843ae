// Exception types and the per-call argument checks of the throwing API.
//
// The real-time functions never throw; they return a gtc::Status. The checks
// below are for the throwing side (Python bindings, setup code): each message
// names the argument, what was expected and what was given.
#pragma once

#include <Eigen/Core>
#include <cmath>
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

}  // namespace check
}  // namespace gtc
