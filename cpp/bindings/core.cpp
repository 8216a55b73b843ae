// gtc._core: a thin binding of the C++ core, one-to-one with it.
// numpy float64 in and out. Every state argument goes through VectorArg (a
// view of a C-contiguous float64 vector, else one numpy conversion; shape and
// finiteness checked in one pass, ValueError naming the argument) and every
// out= through OutArg (filled in place, or refused: TypeError naming out).
#include "gtc/adaptive.hpp"
#include "gtc/baselines.hpp"
#include "gtc/controller.hpp"
#include "gtc/dynamics.hpp"
#include "gtc/elastic_plant.hpp"
#include "gtc/errors.hpp"
#include "gtc/observer.hpp"
#include "gtc/regressor.hpp"
#include "gtc/robot.hpp"
#include "gtc/rollout.hpp"
#include "gtc/task_controller.hpp"
#include "gtc/timing.hpp"

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <initializer_list>
#include <memory>
#include <optional>
#include <utility>

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using In = Eigen::Ref<const Eigen::VectorXd>;

gtc::RobotOptions makeOptions(const std::vector<std::string>& locked_joints,
                              const std::vector<double>& locked_positions,
                              const std::string& ee_frame, const Vector& armature,
                              int physical) {
  gtc::RobotOptions o;
  o.locked_joints = locked_joints;
  o.locked_positions = locked_positions;
  o.ee_frame = ee_frame;
  o.armature = armature;
  if (physical < 0 || physical > 2)
    throw std::invalid_argument("physical: expected 0 (check), 1 (warn) or 2 (ignore), got " +
                                std::to_string(physical));
  o.physical = static_cast<gtc::PhysicalCheck>(physical);
  return o;
}

// numpy's functions, looked up once (kept for the life of the process)
nb::handle numpyFunction(const char* name) {
  static nb::handle np = nb::module_::import_("numpy").release();
  return nb::object(np.attr(name)).release();
}

std::string shortRepr(nb::handle h) {
  std::string r = nb::repr(h).c_str();
  return r.size() > 60 ? r.substr(0, 57) + "..." : r;
}

// a Python buffer held for the life of this object (also when a constructor
// that owns it throws)
class Buffer {
 public:
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() { release(); }
  // a C-contiguous buffer with its format (writable if asked); false, and no
  // Python error set, when the object offers none
  bool get(nb::handle h, bool writable) {
    release();
    if (!PyObject_CheckBuffer(h.ptr())) return false;
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(h.ptr(), &view_, flags) != 0) {
      PyErr_Clear();
      return false;
    }
    held_ = true;
    return true;
  }
  void release() {
    if (held_) PyBuffer_Release(&view_);
    held_ = false;
  }
  // native float64 values, ndim 1 (or ndim 0 when a scalar is allowed)
  bool float64(Eigen::Index n, bool scalar_ok = false) const {
    const char* f = view_.format ? view_.format : "B";
    if (*f == '=' || *f == '<' || *f == '@') ++f;
    const bool dtype = view_.itemsize == 8 && f[0] == 'd' && f[1] == '\0';
    return dtype && ((view_.ndim == 1 && view_.shape[0] == n) || (scalar_ok && view_.ndim == 0 && n == 1));
  }
  const Py_buffer& view() const { return view_; }
  double* data() const { return static_cast<double*>(view_.buf); }

 private:
  Py_buffer view_{};
  bool held_ = false;
};

// a state argument in a binding's signature: None is let through to VectorArg,
// which refuses it naming the argument (nanobind would refuse it itself with
// its signature dump, naming nothing)
auto state(const char* name) { return nb::arg(name).none(); }

// a state argument of shape (n,): a view of the caller's array when it is a
// C-contiguous float64 vector (no copy), else a float64 copy by numpy.asarray.
// Its shape and finite values are checked here, with errors naming it.
class VectorArg {
 public:
  VectorArg(const char* name, nb::handle h, Eigen::Index n) {
    if (h.is_none())
      throw std::invalid_argument(std::string(name) + ": expected a float64 array of shape (" +
                                  std::to_string(n) + ",), got None");
    if (!view(h, n)) convert(name, h, n);
    gtc::check::finite(name, map_);
  }
  VectorArg(const VectorArg&) = delete;
  VectorArg& operator=(const VectorArg&) = delete;
  const Eigen::Map<const Vector>& map() const { return map_; }
  In ref() const { return In(map_); }

 private:
  bool view(nb::handle h, Eigen::Index n) {
    if (!buffer_.get(h, false)) return false;
    if (!buffer_.float64(n, true)) {
      buffer_.release();
      return false;
    }
    new (&map_) Eigen::Map<const Vector>(buffer_.data(), n);
    return true;
  }

  void convert(const char* name, nb::handle h, Eigen::Index n) {
    static nb::handle asarray = numpyFunction("asarray");
    static nb::handle ascontiguousarray = numpyFunction("ascontiguousarray");
    nb::object a;
    std::string kind;
    try {
      // real numbers only: numpy would drop an imaginary part or parse a string
      a = asarray(h);
      kind = nb::str(a.attr("dtype").attr("kind")).c_str();
      if (kind == "O") {
        a = asarray(a, "float64");
        kind = "f";
      }
    } catch (nb::python_error&) {
      throw std::invalid_argument(std::string(name) + ": expected an array of " +
                                  std::to_string(n) + " numbers, got " + shortRepr(h));
    }
    if (kind != "f" && kind != "i" && kind != "u")
      throw std::invalid_argument(std::string(name) + ": expected an array of " +
                                  std::to_string(n) + " numbers, got " + shortRepr(h) +
                                  " (dtype kind '" + kind +
                                  "': a float64 array of real numbers is needed)");
    try {
      a = asarray(a, "float64");
    } catch (nb::python_error&) {
      throw std::invalid_argument(std::string(name) + ": expected an array of " +
                                  std::to_string(n) + " numbers, got " + shortRepr(h));
    }
    const nb::tuple shape = nb::borrow<nb::tuple>(a.attr("shape"));
    const bool scalar_ok = shape.size() == 0 && n == 1;
    if (!scalar_ok && !(shape.size() == 1 && nb::cast<Eigen::Index>(shape[0]) == n))
      throw std::invalid_argument(std::string(name) + ": expected shape (" + std::to_string(n) +
                                  ",), got " + std::string(nb::repr(shape).c_str()));
    keep_ = ascontiguousarray(a);
    if (!view(keep_, n))
      throw std::invalid_argument(std::string(name) + ": expected an array of " +
                                  std::to_string(n) + " numbers, got " + shortRepr(h));
  }

  // members go in reverse order: the buffer is released before its copy
  nb::object keep_;  // the converted copy, if one was needed
  Buffer buffer_;
  Eigen::Map<const Vector> map_{nullptr, 0};
};

// the out= argument: the caller's array, filled in place, which must be a
// writable C-contiguous float64 array of shape (n,) (TypeError naming out;
// ValueError for a wrong shape) -- never a temporary that leaves it stale;
// or a new array when out is None
class OutArg {
 public:
  OutArg(nb::handle out, Eigen::Index n) {
    if (out.is_none()) {
      static nb::handle empty = numpyFunction("empty");
      array_ = empty(n);
    } else {
      array_ = nb::borrow(out);
    }
    if (buffer_.get(array_, true)) {
      const Py_buffer& b = buffer_.view();
      if (b.ndim == 1 && buffer_.float64(b.shape[0])) {
        if (b.shape[0] != n)
          throw std::invalid_argument("out: expected shape (" + std::to_string(n) + ",), got (" +
                                      std::to_string(b.shape[0]) + ",)");
        new (&map_) Eigen::Map<Vector>(buffer_.data(), n);
        return;
      }
      buffer_.release();
    }
    throw nb::type_error(refusal(out, n).c_str());
  }
  OutArg(const OutArg&) = delete;
  OutArg& operator=(const OutArg&) = delete;
  Eigen::Map<Vector>& map() { return map_; }
  nb::object result() { return array_; }

 private:
  // what out must be and what it is
  static std::string refusal(nb::handle out, Eigen::Index n) {
    auto text = [](nb::handle h) { return std::string(nb::str(h).c_str()); };
    std::string got;
    if (nb::hasattr(out, "dtype") && nb::hasattr(out, "flags") && nb::hasattr(out, "shape")) {
      const nb::object flags = out.attr("flags");
      const bool writable = PyObject_IsTrue(nb::object(flags.attr("writeable")).ptr()) == 1;
      const bool contiguous = PyObject_IsTrue(nb::object(flags.attr("c_contiguous")).ptr()) == 1;
      got = std::string(writable ? "" : "read-only ") + (contiguous ? "" : "non-contiguous ") +
            text(out.attr("dtype")) + " array of shape " + text(nb::repr(out.attr("shape")));
      got = (std::string("aeiou").find(got[0]) != std::string::npos ? "an " : "a ") + got;
    } else {
      got = "an object of type " + text(nb::type_name(out.type()));
    }
    return "out: expected a writable C-contiguous float64 array of shape (" + std::to_string(n) +
           ",), got " + got;
  }

  nb::object array_;
  Buffer buffer_;
  Eigen::Map<Vector> map_{nullptr, 0};
};

// a new (n,) numpy array holding v
nb::object newArray(const Vector& v) {
  OutArg out(nb::none(), v.size());
  out.map() = v;
  return out.result();
}

// a compute call's status on the throwing side: a non-finite result of
// finite inputs is gtc::NonFiniteResult (NonFiniteResultError in Python)
template <typename Out>
void throwStatus(gtc::Status status, const char* call, const char* out_name, const Out& out,
                 std::initializer_list<std::pair<const char*, const VectorArg*>> args) {
  if (status == gtc::Status::kOk) return;
  if (status == gtc::Status::kNonFiniteResult) {
    std::vector<In> refs;
    refs.reserve(args.size());
    std::vector<std::pair<const char*, const In*>> inputs;
    for (const auto& [name, arg] : args) {
      refs.push_back(arg->ref());
      inputs.emplace_back(name, &refs.back());
    }
    throw gtc::NonFiniteResult(gtc::check::nonFiniteResultMessage(call, out_name, out, inputs));
  }
  throw std::invalid_argument(std::string(call) + ": " + gtc::toString(status));
}

const char* kindName(gtc::JointKind k) {
  switch (k) {
    case gtc::JointKind::kRevolute: return "revolute";
    case gtc::JointKind::kContinuous: return "continuous";
    case gtc::JointKind::kPrismatic: return "prismatic";
  }
  return "unknown";
}

pinocchio::ReferenceFrame parseReference(const std::string& name) {
  if (name == "local_world_aligned") return pinocchio::LOCAL_WORLD_ALIGNED;
  if (name == "world") return pinocchio::WORLD;
  if (name == "local") return pinocchio::LOCAL;
  throw std::invalid_argument(
      "reference: expected one of 'local_world_aligned', 'world', 'local', got '" + name + "'");
}

// a private copy of a controller for a rollout that runs without the GIL:
// two rollouts of one controller in two threads must not share its workspace
std::unique_ptr<gtc::JointController> privateCopy(const gtc::JointController& c) {
  if (auto* t = dynamic_cast<const gtc::TaskTrackingController*>(&c))
    return std::make_unique<gtc::TaskTrackingController>(*t);
  if (auto* g = dynamic_cast<const gtc::TrackingController*>(&c))
    return std::make_unique<gtc::TrackingController>(*g);
  if (auto* ct = dynamic_cast<const gtc::ComputedTorque*>(&c))
    return std::make_unique<gtc::ComputedTorque>(*ct);
  if (auto* pd = dynamic_cast<const gtc::PDGravity*>(&c)) return std::make_unique<gtc::PDGravity>(*pd);
  if (auto* a = dynamic_cast<const gtc::AdaptiveController*>(&c))
    return std::make_unique<gtc::AdaptiveController>(*a);
  throw std::invalid_argument(
      "controller: expected a gtc controller (GTC family, adaptive GTC, baselines, TaskGTC)");
}

template <typename T>
struct Tag {
  using type = T;
};

gtc::Gains makeGains(const Vector& K, const Vector& Omega, int form, const Vector& h_diag,
                     const Matrix& h_full, double alpha, double beta) {
  gtc::Gains g;
  g.K = K;
  g.Omega = Omega;
  switch (form) {
    case 0: g.H = gtc::Damping::diag(h_diag); break;
    case 1: g.H = gtc::Damping::matrix(h_full); break;
    case 2: g.H = gtc::Damping::inertiaScaled(alpha, beta); break;
    default: throw std::invalid_argument("form: expected 0, 1 or 2, got " + std::to_string(form));
  }
  return g;
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "gtc C++ core (private; use the gtc package)";

  nb::exception<gtc::ModelError>(m, "ModelError", PyExc_ValueError);
  nb::exception<gtc::NonFiniteResult>(m, "NonFiniteResultError", PyExc_ValueError);
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const gtc::FileNotFound& e) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
    }
  });

  auto from_urdf = [](bool is_file) {
    return [is_file](const std::string& source, const std::vector<std::string>& locked_joints,
                     const std::vector<double>& locked_positions, const std::string& ee_frame,
                     const Vector& armature, int physical) {
      const gtc::RobotOptions o =
          makeOptions(locked_joints, locked_positions, ee_frame, armature, physical);
      return is_file ? gtc::Robot::fromUrdfFile(source, o) : gtc::Robot::fromUrdfString(source, o);
    };
  };
  nb::class_<gtc::Robot>(m, "Robot")
      .def_static("from_urdf_file", from_urdf(true), "path"_a, "locked_joints"_a,
                  "locked_positions"_a, "ee_frame"_a, "armature"_a, "physical"_a = 0)
      .def_static("from_urdf_string", from_urdf(false), "xml"_a, "locked_joints"_a,
                  "locked_positions"_a, "ee_frame"_a, "armature"_a, "physical"_a = 0)
      .def_prop_ro("name", &gtc::Robot::name)
      .def_prop_ro("nv", &gtc::Robot::nv)
      .def_prop_ro("nq", &gtc::Robot::nq)
      .def_prop_ro("joint_names", &gtc::Robot::jointNames)
      .def_prop_ro("joint_kinds",
                   [](const gtc::Robot& r) {
                     std::vector<std::string> out;
                     for (auto k : r.jointKinds()) out.emplace_back(kindName(k));
                     return out;
                   })
      .def_prop_ro("position_lower", [](const gtc::Robot& r) { return Vector(r.positionLower()); })
      .def_prop_ro("position_upper", [](const gtc::Robot& r) { return Vector(r.positionUpper()); })
      .def_prop_ro("velocity_limit", [](const gtc::Robot& r) { return Vector(r.velocityLimit()); })
      .def_prop_ro("torque_limit", [](const gtc::Robot& r) { return Vector(r.torqueLimit()); })
      .def_prop_ro("armature", [](const gtc::Robot& r) { return Vector(r.armature()); })
      .def_prop_ro("gravity_vector",
                   [](const gtc::Robot& r) { return Eigen::Vector3d(r.model().gravity.linear()); })
      .def_prop_ro("total_mass", &gtc::Robot::totalMass)
      .def_prop_ro("ee_frame", &gtc::Robot::eeFrameName)
      .def_prop_ro("ee_frame_id", [](const gtc::Robot& r) { return (std::size_t)r.eeFrame(); })
      .def("frame_id", [](const gtc::Robot& r, const std::string& n) { return (std::size_t)r.frameId(n); },
           "name"_a)
      .def_prop_ro("frame_names", &gtc::Robot::frameNames)
      // (link, condition, mass [kg], principal moments (3,) [kg m^2], message)
      .def_prop_ro("physical_violations", [](const gtc::Robot& r) {
        std::vector<std::tuple<std::string, std::string, double, Eigen::Vector3d, std::string>> out;
        for (const auto& v : r.physicalViolations())
          out.emplace_back(v.link, v.condition, v.mass, v.principal, v.message());
        return out;
      });

  nb::class_<gtc::Workspace>(m, "Workspace")
      .def(nb::init<const gtc::Robot&>(), "robot"_a, nb::keep_alive<1, 2>());

  // dynamics: the state arguments through VectorArg, out= through OutArg
  using Obj = nb::handle;
  m.def(
      "mass_matrix",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q) {
        const VectorArg q_("q", q, r.nv());
        Matrix M(r.nv(), r.nv());
        gtc::checked::massMatrix(r, ws, q_.map(), M);
        return M;
      },
      "robot"_a, "ws"_a, state("q"), "M(q) [kg m^2], shape (nv, nv)");
  m.def(
      "coriolis_matrix",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj qd) {
        const VectorArg q_("q", q, r.nv()), qd_("qd", qd, r.nv());
        Matrix C(r.nv(), r.nv());
        gtc::checked::coriolisMatrix(r, ws, q_.map(), qd_.map(), C);
        return C;
      },
      "robot"_a, "ws"_a, state("q"), state("qd"), "Christoffel C(q, qd), shape (nv, nv)");
  m.def(
      "gravity",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj out) {
        const VectorArg q_("q", q, r.nv());
        OutArg g(out, r.nv());
        gtc::checked::gravity(r, ws, q_.map(), g.map());
        return g.result();
      },
      "robot"_a, "ws"_a, state("q"), "out"_a = nb::none(), "g(q) [Nm], shape (nv,)");
  m.def(
      "inverse_dynamics",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj qd, Obj qdd, Obj out) {
        const int n = r.nv();
        const VectorArg q_("q", q, n), qd_("qd", qd, n), qdd_("qdd", qdd, n);
        OutArg tau(out, n);
        gtc::checked::inverseDynamics(r, ws, q_.map(), qd_.map(), qdd_.map(), tau.map());
        return tau.result();
      },
      "robot"_a, "ws"_a, state("q"), state("qd"), state("qdd"), "out"_a = nb::none(),
      "M qdd + C qd + g [Nm], shape (nv,)");
  m.def(
      "passivity_torque",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj qd, Obj qd_ref, Obj qdd_ref, Obj out) {
        const int n = r.nv();
        const VectorArg q_("q", q, n), qd_("qd", qd, n), qd_ref_("qd_ref", qd_ref, n),
            qdd_ref_("qdd_ref", qdd_ref, n);
        OutArg tau(out, n);
        gtc::checked::passivityTorque(r, ws, q_.map(), qd_.map(), qd_ref_.map(), qdd_ref_.map(),
                                      tau.map());
        return tau.result();
      },
      "robot"_a, "ws"_a, state("q"), state("qd"), state("qd_ref"), state("qdd_ref"),
      "out"_a = nb::none(),
      "M(q) qdd_ref + C(q, qd) qd_ref + g(q) [Nm] in one recursive pass, shape (nv,)");
  m.def(
      "forward_dynamics",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj qd, Obj tau, Obj out) {
        const int n = r.nv();
        const VectorArg q_("q", q, n), qd_("qd", qd, n), tau_("tau", tau, n);
        OutArg qdd(out, n);
        gtc::checked::forwardDynamics(r, ws, q_.map(), qd_.map(), tau_.map(), qdd.map());
        return qdd.result();
      },
      "robot"_a, "ws"_a, state("q"), state("qd"), state("tau"), "out"_a = nb::none(),
      "M^-1 (tau - C qd - g) [rad/s^2], shape (nv,)");
  m.def(
      "frame_jacobian",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, std::size_t frame,
         const std::string& reference) {
        const VectorArg q_("q", q, r.nv());
        Matrix6x J(6, r.nv());
        gtc::checked::frameJacobian(r, ws, q_.map(), frame, parseReference(reference), J);
        return J;
      },
      "robot"_a, "ws"_a, state("q"), "frame"_a, "reference"_a, "J(q), shape (6, nv)");
  m.def(
      "frame_position",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, std::size_t frame) {
        const VectorArg q_("q", q, r.nv());
        Eigen::Vector3d p;
        gtc::checked::framePosition(r, ws, q_.map(), frame, p);
        return p;
      },
      "robot"_a, "ws"_a, state("q"), "frame"_a,
      "world position of a frame's origin [m], shape (3,)");
  m.def(
      "frame_jdot_qd",
      [](const gtc::Robot& r, gtc::Workspace& ws, Obj q, Obj qd, std::size_t frame,
         const std::string& reference) {
        const VectorArg q_("q", q, r.nv()), qd_("qd", qd, r.nv());
        Eigen::Matrix<double, 6, 1> a;
        gtc::checked::frameJdotQd(r, ws, q_.map(), qd_.map(), frame, parseReference(reference), a);
        return a;
      },
      "robot"_a, "ws"_a, state("q"), state("qd"), "frame"_a, "reference"_a,
      "J_dot(q, qd) qd, shape (6,)");

  // the passivity regressor
  nb::class_<gtc::RegressorWorkspace>(m, "RegressorWorkspace")
      .def(nb::init<const gtc::Robot&>(), "robot"_a, nb::keep_alive<1, 2>());
  auto columns = [](bool armature, bool friction, double coulomb_velocity) {
    gtc::RegressorColumns c;
    c.armature = armature;
    c.friction = friction;
    c.coulomb_velocity = coulomb_velocity;
    return c;
  };
  m.def(
      "inertial_parameters",
      [columns](const gtc::Robot& r, bool armature, bool friction) {
        return gtc::inertialParameters(r, columns(armature, friction, 0.01));
      },
      "robot"_a, "armature"_a, "friction"_a,
      "theta of the model: 10 per body (Pinocchio's toDynamicParameters), [armature], [friction zeros]");
  m.def(
      "passivity_regressor",
      [columns](const gtc::Robot& r, gtc::RegressorWorkspace& ws, const In& q, const In& qd,
                const In& qd_ref, const In& qdd_ref, bool armature, bool friction,
                double coulomb_velocity) {
        const gtc::RegressorColumns c = columns(armature, friction, coulomb_velocity);
        Matrix Y(r.nv(), c.count(r));
        gtc::checked::passivityRegressor(r, ws, q, qd, qd_ref, qdd_ref, Y, c);
        return Y;
      },
      "robot"_a, "ws"_a, "q"_a, "qd"_a, "qd_ref"_a, "qdd_ref"_a, "armature"_a, "friction"_a,
      "coulomb_velocity"_a, "Y with Y theta = M qdd_ref + C(q, qd) qd_ref + g [+ extras], shape (nv, p)");
  // the stacked regressor of T samples for identification: rows t nv .. t nv + nv - 1
  // are passivity_regressor(q_t, qd_t, qd_t, qdd_t), the ordinary inverse-dynamics
  // regressor; one workspace of its own, the loop without the GIL
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using RowIn = Eigen::Ref<const RowMatrix>;
  // out=: the caller's writable C-contiguous float64 (T nv, p) array, filled in
  // place (TypeError naming out, as OutArg; ValueError for a wrong shape), or a new one
  m.def(
      "stacked_regressor",
      [columns](const gtc::Robot& r, const RowIn& q, const RowIn& qd, const RowIn& qdd, bool armature,
                bool friction, double coulomb_velocity, nb::handle out) -> nb::object {
        const Eigen::Index n = r.nv(), T = q.rows();
        const std::pair<const char*, const RowIn*> args[] = {{"q", &q}, {"qd", &qd}, {"qdd", &qdd}};
        for (const auto& [name, x] : args)
          if (x->rows() != T || x->cols() != n || T == 0)
            throw std::invalid_argument(std::string(name) + ": expected shape (T, " + std::to_string(n) +
                                        ") with T >= 1 the same for q, qd, qdd, got (" +
                                        std::to_string(x->rows()) + ", " + std::to_string(x->cols()) + ")");
        if (!(coulomb_velocity > 0.0) || !std::isfinite(coulomb_velocity))
          throw std::invalid_argument("coulomb_velocity: expected a finite value > 0 [rad/s], got " +
                                      std::to_string(coulomb_velocity));
        const gtc::RegressorColumns c = columns(armature, friction, coulomb_velocity);
        const Eigen::Index p = c.count(r);
        const std::string shape = "(" + std::to_string(T * n) + ", " + std::to_string(p) + ")";
        nb::object array;
        if (out.is_none()) {
          static nb::handle empty = numpyFunction("empty");
          array = empty(nb::make_tuple(T * n, p));
        } else {
          array = nb::borrow(out);
        }
        Buffer buffer;
        bool ok = buffer.get(array, true);
        if (ok) {
          const Py_buffer& b = buffer.view();
          const char* f = b.format ? b.format : "B";
          if (*f == '=' || *f == '<' || *f == '@') ++f;
          ok = b.itemsize == 8 && f[0] == 'd' && f[1] == '\0' && b.ndim == 2;
          if (ok && (b.shape[0] != T * n || b.shape[1] != p))
            throw std::invalid_argument("out: expected shape " + shape + ", got (" + std::to_string(b.shape[0]) +
                                        ", " + std::to_string(b.shape[1]) + ")");
        }
        if (!ok) {
          std::string got = "an object of type " + std::string(nb::type_name(out.type()).c_str());
          if (nb::hasattr(out, "dtype") && nb::hasattr(out, "shape")) {
            const nb::object dtype = out.attr("dtype"), dims = out.attr("shape");
            got = "an array of dtype " + std::string(nb::str(nb::handle(dtype)).c_str()) + " and shape " +
                  std::string(nb::repr(dims).c_str()) + " (read-only, not C-contiguous or of another dtype)";
          }
          throw nb::type_error(("out: expected a writable C-contiguous float64 array of shape " + shape + ", got " + got)
                                   .c_str());
        }
        Eigen::Map<RowMatrix> Y(buffer.data(), T * n, p);
        Eigen::Index bad = -1;
        {
          nb::gil_scoped_release release;
          gtc::RegressorWorkspace ws(r);
          Matrix Yt(n, p);
          Vector qt(n), qdt(n), qddt(n);
          for (Eigen::Index t = 0; t < T; ++t) {
            qt = q.row(t).transpose();
            qdt = qd.row(t).transpose();
            qddt = qdd.row(t).transpose();
            if (gtc::passivityRegressor(r, ws, qt, qdt, qdt, qddt, Yt, c) != gtc::Status::kOk) {
              bad = t;
              break;
            }
            Y.middleRows(t * n, n) = Yt;
          }
        }
        if (bad >= 0)
          throw std::invalid_argument("q, qd, qdd: expected finite values, got a non-finite one at sample " +
                                      std::to_string(bad));
        return array;
      },
      "robot"_a, "q"_a, "qd"_a, "qdd"_a, "armature"_a, "friction"_a, "coulomb_velocity"_a, "out"_a = nb::none(),
      "the stacked regressor (T nv, p) of samples q, qd, qdd (T, nv): Y_t theta = M qdd + C qd + g [+ extras]; "
      "out: a writable C-contiguous float64 (T nv, p) array filled in place");
  m.def("nearest_physical", &gtc::nearestPhysical, "pi"_a, "min_eigenvalue"_a,
        "max_radius"_a = gtc::kMaxRadiusOfGyration,
        "pi (10 N,) with every body's second moment about its CoM raised to >= min_eigenvalue [kg m^2]");
  m.attr("MAX_RADIUS_OF_GYRATION") = gtc::kMaxRadiusOfGyration;
  m.def(
      "body_links",
      [](const gtc::Robot& r) {
        // per body (joint 1 .. N): the links merged into it, the joint's own link first
        std::vector<std::vector<std::string>> out(r.model().njoints - 1);
        for (const auto& f : r.model().frames)
          if (f.type == pinocchio::BODY && f.parentJoint > 0) out[f.parentJoint - 1].push_back(f.name);
        return out;
      },
      "robot"_a);

  m.def(
      "time_dynamics",
      [](const gtc::Robot& r, int calls, int samples, std::uint32_t seed) {
        const gtc::DynamicsTiming t = gtc::timeDynamics(r, calls, samples, seed);
        return std::map<std::string, double>{{"mass_matrix", t.mass_matrix},
                                             {"coriolis_matrix", t.coriolis_matrix},
                                             {"gravity", t.gravity},
                                             {"rnea", t.rnea},
                                             {"passivity_torque", t.passivity_torque},
                                             {"gtc_torque", t.gtc_torque}};
      },
      "robot"_a, "calls"_a, "samples"_a, "seed"_a = 0, nb::call_guard<nb::gil_scoped_release>(),
      "median time of one C++ call [ns] per dynamics function");

  // controllers
  nb::class_<gtc::JointController>(m, "JointController");
  // beta(t) of H = (alpha + beta) M, set in the same call as the torque (NaN: unchanged)
  auto set_beta = [](gtc::TrackingController& c, double beta) {
    if (std::isnan(beta)) return;
    if (c.setBeta(beta) != gtc::Status::kOk)
      throw std::invalid_argument(
          "beta: expected a finite value >= 0 with H = (alpha + beta) M, got " +
          std::to_string(beta));
  };
  auto internals_dict = [](const gtc::Internals& i) {
    nb::dict d;
    d["q_err"] = newArray(i.q_err);
    d["qd_err"] = newArray(i.qd_err);
    d["s"] = newArray(i.s);
    d["qd_ref"] = newArray(i.qd_ref);
    d["qdd_ref"] = newArray(i.qdd_ref);
    d["V"] = i.V;
    d["V_star"] = i.V_star_defined ? nb::cast(i.V_star) : nb::none();
    return d;
  };
  // one GTC tick: the five state arguments checked in one pass, out= filled,
  // a non-finite result raised
  auto gtc_tick = [set_beta](gtc::TrackingController& c, Obj q, Obj qd, Obj q_des, Obj qd_des,
                             Obj qdd_des, Obj out, double beta, bool with_internals) {
    const int n = c.robot().nv();
    const VectorArg q_("q", q, n), qd_("qd", qd, n), q_des_("q_des", q_des, n),
        qd_des_("qd_des", qd_des, n), qdd_des_("qdd_des", qdd_des, n);
    OutArg tau(out, n);
    set_beta(c, beta);
    const gtc::Status status = c.torque(q_.map(), qd_.map(), q_des_.map(), qd_des_.map(),
                                        qdd_des_.map(), tau.map(), with_internals);
    throwStatus(status, "torque", "tau", tau.map(),
                {{"q", &q_}, {"qd", &qd_}, {"q_des", &q_des_}, {"qd_des", &qd_des_},
                 {"qdd_des", &qdd_des_}});
    return tau.result();
  };
  nb::class_<gtc::TrackingController, gtc::JointController>(m, "TrackingController")
      .def(
          "__init__",
          [](gtc::TrackingController* self, const gtc::Robot& robot, const Vector& K,
             const Vector& Omega, int form, const Vector& h_diag, const Matrix& h_full,
             double alpha, double beta, bool allow_uncertified) {
            new (self) gtc::TrackingController(
                robot, makeGains(K, Omega, form, h_diag, h_full, alpha, beta), allow_uncertified);
          },
          "robot"_a, "K"_a, "Omega"_a, "form"_a, "h_diag"_a, "h_full"_a, "alpha"_a, "beta"_a,
          "allow_uncertified"_a, nb::keep_alive<1, 2>())
      .def(
          "torque",
          [gtc_tick](gtc::TrackingController& c, Obj q, Obj qd, Obj q_des, Obj qd_des,
                     Obj qdd_des, Obj out, double beta) {
            return gtc_tick(c, q, qd, q_des, qd_des, qdd_des, out, beta, false);
          },
          state("q"), state("qd"), state("q_des"), state("qd_des"), state("qdd_des"),
          "out"_a = nb::none(), "beta"_a = NAN, "the GTC torque (12) [Nm], shape (nv,)")
      .def(
          "torque_and_internals",
          [gtc_tick, internals_dict](gtc::TrackingController& c, Obj q, Obj qd, Obj q_des,
                                     Obj qd_des, Obj qdd_des, double beta) {
            nb::object tau = gtc_tick(c, q, qd, q_des, qd_des, qdd_des, nb::none(), beta, true);
            return nb::make_tuple(tau, internals_dict(c.internals()));
          },
          state("q"), state("qd"), state("q_des"), state("qd_des"), state("qdd_des"),
          "beta"_a = NAN,
          "(tau, internals) of one call")
      .def("set_gains",
           [](gtc::TrackingController& c, const Vector& K, const Vector& Omega, int form,
              const Vector& h_diag, const Matrix& h_full, double alpha, double beta) {
             const gtc::GainCheck r =
                 c.setGains(makeGains(K, Omega, form, h_diag, h_full, alpha, beta));
             if (r.status != gtc::Status::kOk) throw std::invalid_argument(r.message());
           })
      .def("set_beta", set_beta, "beta"_a)
      .def_prop_ro("certificate",
                   [](const gtc::TrackingController& c) { return gtc::toString(c.certificate()); })
      .def_prop_ro("certificate_reason", &gtc::TrackingController::certificateReason)
      .def_prop_ro("internals", [internals_dict](const gtc::TrackingController& c) {
        return internals_dict(c.internals());
      });

  nb::class_<gtc::AdaptiveController, gtc::JointController>(m, "AdaptiveController")
      .def(
          "__init__",
          [](gtc::AdaptiveController* self, const gtc::Robot& robot, const Vector& K,
             const Vector& Omega, int form, const Vector& h_diag, const Matrix& h_full, int law,
             double dt, bool friction, double coulomb_velocity, const std::vector<int>& adapted,
             const Matrix& Gamma, const Vector& gamma, const Vector& lower, const Vector& upper,
             double dead_zone, double sigma, const Vector& theta0, bool allow_uncertified) {
            if (law < 0 || law > 1)
              throw std::invalid_argument("law: expected 0 (gradient) or 1 (natural), got " + std::to_string(law));
            gtc::AdaptationOptions o;
            o.law = static_cast<gtc::AdaptationLaw>(law);
            o.dt = dt;
            o.friction = friction;
            o.coulomb_velocity = coulomb_velocity;
            o.adapted = adapted;
            o.Gamma = Gamma;
            o.gamma = gamma;
            o.lower = lower;
            o.upper = upper;
            o.dead_zone = dead_zone;
            o.sigma = sigma;
            new (self) gtc::AdaptiveController(robot, makeGains(K, Omega, form, h_diag, h_full, 0.0, 0.0),
                                               o, theta0, allow_uncertified);
          },
          "robot"_a, "K"_a, "Omega"_a, "form"_a, "h_diag"_a, "h_full"_a, "law"_a, "dt"_a,
          "friction"_a, "coulomb_velocity"_a, "adapted"_a, "Gamma"_a, "gamma"_a, "lower"_a,
          "upper"_a, "dead_zone"_a, "sigma"_a, "theta0"_a, "allow_uncertified"_a,
          nb::keep_alive<1, 2>())
      .def(
          "torque",
          [](gtc::AdaptiveController& c, Obj q, Obj qd, Obj q_des, Obj qd_des, Obj qdd_des, Obj out) {
            const int n = c.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n), q_des_("q_des", q_des, n),
                qd_des_("qd_des", qd_des, n), qdd_des_("qdd_des", qdd_des, n);
            OutArg tau(out, n);
            const gtc::Status status =
                c.torque(q_.map(), qd_.map(), q_des_.map(), qd_des_.map(), qdd_des_.map(), tau.map());
            if (status == gtc::Status::kNonFiniteResult && c.parameters().allFinite())
              throw gtc::NonFiniteResult("torque: the result is not finite although the state and the estimate are "
                                         "(an overflow)");
            // with finite inputs only a diverged (non-finite) estimate fails otherwise
            if (status != gtc::Status::kOk)
              throw std::runtime_error(std::string("torque: ") + gtc::toString(status) +
                                       ": the estimate is not finite (the adaptation diverged; reset() it)");
            return tau.result();
          },
          state("q"), state("qd"), state("q_des"), state("qd_des"), state("qdd_des"),
          "out"_a = nb::none())
      .def(
          "parameter_rate",
          [](gtc::AdaptiveController& c, Obj q, Obj qd, Obj q_des, Obj qd_des, Obj qdd_des) {
            const int n = c.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n), q_des_("q_des", q_des, n),
                qd_des_("qd_des", qd_des, n), qdd_des_("qdd_des", qdd_des, n);
            Vector rate(c.parameters().size());
            const gtc::Status status =
                c.parameterRate(q_.map(), qd_.map(), q_des_.map(), qd_des_.map(), qdd_des_.map(), rate);
            if (status == gtc::Status::kNonFiniteResult && c.parameters().allFinite())
              throw gtc::NonFiniteResult("parameter_rate: the result is not finite although the state and the "
                                         "estimate are (an overflow)");
            if (status != gtc::Status::kOk)
              throw std::runtime_error(std::string("parameter_rate: ") + gtc::toString(status) +
                                       ": the estimate is not finite (the adaptation diverged; reset() it)");
            return rate;
          },
          state("q"), state("qd"), state("q_des"), state("qd_des"), state("qdd_des"))
      .def_prop_ro("parameters", [](const gtc::AdaptiveController& c) { return Vector(c.parameters()); })
      .def_prop_ro("initial_parameters",
                   [](const gtc::AdaptiveController& c) { return Vector(c.initialParameters()); })
      .def("reset", &gtc::AdaptiveController::reset)
      .def(
          "set_parameters",
          [](gtc::AdaptiveController& c, const In& theta) {
            gtc::check::vector("theta", theta, c.parameters().size());
            if (c.setParameters(theta) != gtc::Status::kOk)
              throw std::invalid_argument(
                  "theta: expected a positive definite pseudo-inertia for every body the natural law adapts");
          },
          "theta"_a)
      .def_prop_ro("adapted", [](const gtc::AdaptiveController& c) { return c.adapted(); })
      .def_prop_ro("frozen_steps", &gtc::AdaptiveController::frozenSteps)
      .def_prop_ro("adaptation_steps", &gtc::AdaptiveController::adaptationSteps)
      .def_prop_ro("certificate",
                   [](const gtc::AdaptiveController& c) { return gtc::toString(c.certificate()); })
      .def_prop_ro("internals", [](const gtc::AdaptiveController& c) {
        const gtc::Internals& i = c.internals();
        nb::dict d;
        d["q_err"] = Vector(i.q_err);
        d["qd_err"] = Vector(i.qd_err);
        d["s"] = Vector(i.s);
        d["qd_ref"] = Vector(i.qd_ref);
        d["qdd_ref"] = Vector(i.qdd_ref);
        return d;
      });

  // baselines, same torque() as the GTC
  auto bind_baseline = [&m](auto tag, const char* name, const char* g1, const char* g2) {
    using T = typename decltype(tag)::type;
    nb::class_<T, gtc::JointController>(m, name)
        .def(nb::init<const gtc::Robot&, const Vector&, const Vector&>(), "robot"_a,
             nb::arg(g1), nb::arg(g2), nb::keep_alive<1, 2>())
        .def(
            "torque",
            [](T& c, Obj q, Obj qd, Obj q_des, Obj qd_des, Obj qdd_des, Obj out) {
              const int n = c.robot().nv();
              const VectorArg q_("q", q, n), qd_("qd", qd, n), q_des_("q_des", q_des, n),
                  qd_des_("qd_des", qd_des, n), qdd_des_("qdd_des", qdd_des, n);
              OutArg tau(out, n);
              const gtc::Status status = c.torque(q_.map(), qd_.map(), q_des_.map(),
                                                  qd_des_.map(), qdd_des_.map(), tau.map());
              throwStatus(status, "torque", "tau", tau.map(),
                          {{"q", &q_}, {"qd", &qd_}, {"q_des", &q_des_}, {"qd_des", &qd_des_},
                           {"qdd_des", &qdd_des_}});
              return tau.result();
            },
            state("q"), state("qd"), state("q_des"), state("qd_des"), state("qdd_des"),
          "out"_a = nb::none());
  };
  bind_baseline(Tag<gtc::ComputedTorque>{}, "ComputedTorque", "Kp", "Kd");
  bind_baseline(Tag<gtc::PDGravity>{}, "PDGravity", "K", "D");

  nb::class_<gtc::MomentumObserver>(m, "MomentumObserver")
      .def(nb::init<const gtc::Robot&, const Vector&, double>(), "robot"_a, "gain"_a, "dt"_a,
           nb::keep_alive<1, 2>())
      .def(
          "reset",
          [](gtc::MomentumObserver& o, Obj q, Obj qd) {
            const int n = o.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n);
            throwStatus(o.reset(q_.map(), qd_.map()), "reset", "p_hat", o.estimate(),
                        {{"q", &q_}, {"qd", &qd_}});
          },
          state("q"), state("qd"))
      .def(
          "update",
          [](gtc::MomentumObserver& o, Obj q, Obj qd, Obj tau) {
            const int n = o.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n), tau_("tau", tau, n);
            throwStatus(o.update(q_.map(), qd_.map(), tau_.map()), "update", "tau_ext_hat",
                        o.estimate(), {{"q", &q_}, {"qd", &qd_}, {"tau", &tau_}});
            return newArray(o.estimate());
          },
          state("q"), state("qd"), state("tau"))
      .def_prop_ro("estimate", [](const gtc::MomentumObserver& o) { return newArray(o.estimate()); })
      .def_prop_ro("gain", [](const gtc::MomentumObserver& o) { return Vector(o.gain()); })
      .def_prop_ro("dt", &gtc::MomentumObserver::dt);

  // task space
  auto task_internals = [](const gtc::TaskInternals& i) {
    nb::dict d;
    d["x"] = newArray(i.x);
    d["xd"] = newArray(i.xd);
    d["x_err"] = newArray(i.x_err);
    d["xd_err"] = newArray(i.xd_err);
    d["s"] = newArray(i.s);
    d["qd_ref"] = newArray(i.qd_ref);
    d["qdd_ref"] = newArray(i.qdd_ref);
    d["V"] = i.V;
    d["rcond"] = i.rcond;
    d["cos_pitch"] = i.cos_pitch;
    d["damped"] = i.damped;
    return d;
  };
  nb::class_<gtc::TaskTrackingController, gtc::JointController>(m, "TaskTrackingController")
      .def(
          "__init__",
          [](gtc::TaskTrackingController* self, const gtc::Robot& robot, std::size_t frame,
             bool position, bool orientation, const std::vector<int>& joints, const Vector& K,
             const Vector& Omega, const Vector& H, double min_rcond, double min_cos_pitch,
             bool damped_fallback, double damping, const Vector& safe_damping) {
            gtc::TaskSpec task;
            task.frame = frame;
            task.position = position;
            task.orientation = orientation;
            task.joints = joints;
            gtc::TaskOptions o;
            o.min_rcond = min_rcond;
            o.min_cos_pitch = min_cos_pitch;
            o.damped_fallback = damped_fallback;
            o.damping = damping;
            o.safe_damping = safe_damping;
            new (self) gtc::TaskTrackingController(robot, task, {K, Omega, H}, o);
          },
          "robot"_a, "frame"_a, "position"_a, "orientation"_a, "joints"_a, "K"_a, "Omega"_a, "H"_a,
          "min_rcond"_a, "min_cos_pitch"_a, "damped_fallback"_a, "damping"_a, "safe_damping"_a,
          nb::keep_alive<1, 2>())
      .def(
          "torque",
          // (tau, status, internals): internals (a dict) with_lyapunov or when singular, else None
          [task_internals](gtc::TaskTrackingController& c, Obj q, Obj qd, Obj x_des, Obj xd_des,
                           Obj xdd_des, bool with_lyapunov, Obj out) {
            const int n = c.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n), x_des_("x_des", x_des, n),
                xd_des_("xd_des", xd_des, n), xdd_des_("xdd_des", xdd_des, n);
            OutArg tau(out, n);
            const gtc::Status status = c.torque(q_.map(), qd_.map(), x_des_.map(), xd_des_.map(),
                                                xdd_des_.map(), tau.map(), with_lyapunov);
            if (status != gtc::Status::kSingular)
              throwStatus(status, "torque", "tau", tau.map(),
                          {{"q", &q_}, {"qd", &qd_}, {"x_des", &x_des_}, {"xd_des", &xd_des_},
                           {"xdd_des", &xdd_des_}});
            const bool details = with_lyapunov || status != gtc::Status::kOk;
            return nb::make_tuple(tau.result(), gtc::toString(status),
                                  details ? nb::object(task_internals(c.internals())) : nb::none());
          },
          state("q"), state("qd"), state("x_des"), state("xd_des"), state("xdd_des"),
          "with_lyapunov"_a = false,
          "out"_a = nb::none())
      .def(
          "task_state",
          [](gtc::TaskTrackingController& c, Obj q, Obj qd) {
            const int n = c.robot().nv();
            const VectorArg q_("q", q, n), qd_("qd", qd, n);
            c.taskState(q_.map(), qd_.map());
            return nb::make_tuple(newArray(c.internals().x), newArray(c.internals().xd));
          },
          state("q"), state("qd"))
      .def_prop_ro("internals", [task_internals](const gtc::TaskTrackingController& c) {
        return task_internals(c.internals());
      });

  // simulation
  // (frame, anchor, force, stiffness, damping, t_start, t_end, shape, rise)
  using Spring = std::tuple<std::size_t, Eigen::Vector3d, Eigen::Vector3d, double, double, double,
                            double, int, double>;
  // an enum's value from Python: 0 ... hi, else an error naming the parameter and its choices
  static const auto choice = [](const char* name, int v, int hi, const char* names) {
    if (v < 0 || v > hi)
      throw std::invalid_argument(std::string(name) + ": expected " + names + ", got " +
                                  std::to_string(v));
  };
  // the friction, saturation, measurement and pushes both plants take
  static const auto measurementOptions = [](gtc::PlantOptions& o, const Vector& viscous,
                                           const Vector& coulomb, double coulomb_velocity,
                                           const Vector& torque_limit, double q_noise_std,
                                           double qd_noise_std, int velocity, double velocity_cutoff,
                                           int delay_ticks, const std::vector<Spring>& springs,
                                           std::uint64_t seed) {
    o.viscous = viscous;
    o.coulomb = coulomb;
    o.coulomb_velocity = coulomb_velocity;
    o.torque_limit = torque_limit;
    o.q_noise_std = q_noise_std;
    o.qd_noise_std = qd_noise_std;
    choice("velocity", velocity, 2, "0, 1 or 2");
    o.velocity = static_cast<gtc::VelocitySensor>(velocity);
    o.velocity_cutoff = velocity_cutoff;
    o.delay_ticks = delay_ticks;
    for (const Spring& sp : springs) {
      gtc::SpringDamper sd;
      int shape = 0;
      std::tie(sd.frame, sd.anchor, sd.force, sd.stiffness, sd.damping, sd.t_start, sd.t_end, shape,
               sd.rise) = sp;
      choice("shape", shape, 2, "0 (step), 1 (ramp) or 2 (half-sine)");
      sd.shape = static_cast<gtc::ForceShape>(shape);
      o.springs.push_back(sd);
    }
    o.seed = seed;
  };
  // what both plants share, bound once on their interface
  nb::class_<gtc::PlantInterface>(m, "PlantInterface",
                                  "what the rollout needs from a plant (rigid or elastic)")
      .def(
          "reset",
          [](gtc::PlantInterface& p, const In& q, const In& qd) {
            gtc::check::vector("q0", q, p.robot().nv());
            gtc::check::vector("qd0", qd, p.robot().nv());
            p.reset(q, qd);
          },
          "q"_a, "qd"_a)
      .def(
          "step",
          [](gtc::PlantInterface& p, const In& tau, const In& tau_ext) {
            gtc::check::vector("tau", tau, p.robot().nv());
            gtc::check::vector("tau_ext", tau_ext, p.robot().nv());
            return p.step(tau, tau_ext) == gtc::Status::kOk;
          },
          "tau"_a, "tau_ext"_a)
      .def_prop_ro("time", &gtc::PlantInterface::time)
      .def_prop_ro("q", [](const gtc::PlantInterface& p) { return Vector(p.q()); })
      .def_prop_ro("qd", [](const gtc::PlantInterface& p) { return Vector(p.qd()); })
      .def_prop_ro("measured_q", [](const gtc::PlantInterface& p) { return Vector(p.measuredQ()); })
      .def_prop_ro("measured_qd", [](const gtc::PlantInterface& p) { return Vector(p.measuredQd()); })
      .def_prop_ro("tau_applied", [](const gtc::PlantInterface& p) { return Vector(p.tauApplied()); })
      .def_prop_ro("tau_ext", [](const gtc::PlantInterface& p) { return Vector(p.tauExt()); })
      .def_prop_ro("saturated", &gtc::PlantInterface::saturated)
      .def_prop_ro("saturated_ticks",
                   [](const gtc::PlantInterface& p) { return Eigen::VectorXi(p.saturatedTicks()); });

  nb::class_<gtc::Plant, gtc::PlantInterface>(m, "Plant")
      .def(
          "__init__",
          [](gtc::Plant* self, const gtc::Robot& robot, double dt, int substeps, int integrator,
             const Vector& viscous, const Vector& coulomb, double coulomb_velocity,
             const Vector& torque_limit, double q_noise_std, double qd_noise_std, int velocity,
             double velocity_cutoff, int delay_ticks, const std::vector<Spring>& springs,
             std::uint64_t seed, int forward_dynamics) {
            gtc::PlantOptions o;
            choice("forward_dynamics", forward_dynamics, 1, "0 (aba) or 1 (cholesky)");
            o.forward_dynamics = static_cast<gtc::ForwardDynamics>(forward_dynamics);
            o.dt = dt;
            o.substeps = substeps;
            choice("integrator", integrator, 1, "0 (rk4) or 1 (semi-implicit euler)");
            o.integrator = static_cast<gtc::Integrator>(integrator);
            measurementOptions(o, viscous, coulomb, coulomb_velocity, torque_limit, q_noise_std,
                               qd_noise_std, velocity, velocity_cutoff, delay_ticks, springs, seed);
            new (self) gtc::Plant(robot, o);
          },
          "robot"_a, "dt"_a, "substeps"_a, "integrator"_a, "viscous"_a, "coulomb"_a,
          "coulomb_velocity"_a, "torque_limit"_a, "q_noise_std"_a, "qd_noise_std"_a,
          "velocity"_a, "velocity_cutoff"_a, "delay_ticks"_a, "springs"_a, "seed"_a,
          "forward_dynamics"_a = static_cast<int>(gtc::PlantOptions{}.forward_dynamics),
          nb::keep_alive<1, 2>());

  m.attr("MAX_STEPS_PER_TICK") = gtc::kMaxStepsPerTick;
  nb::class_<gtc::ElasticPlant, gtc::PlantInterface>(m, "ElasticPlant")
      .def(
          "__init__",
          [](gtc::ElasticPlant* self, const gtc::Robot& robot, double dt, const Vector& viscous,
             const Vector& coulomb, double coulomb_velocity, const Vector& torque_limit,
             double q_noise_std, double qd_noise_std, int velocity, double velocity_cutoff,
             int delay_ticks, const std::vector<Spring>& springs, std::uint64_t seed,
             const Vector& stiffness, const Vector& damping, const Vector& motor_inertia,
             const Vector& motor_viscous, const Vector& motor_coulomb, const Vector& shaped_inertia,
             const Vector& torque_damping, double torque_rate, double torque_noise_std,
             int torque_derivative, double torque_derivative_cutoff, int position_sensor,
             long encoder_counts, const Vector& gear_ratio, int integrator, int substeps,
             double max_step_omega) {
            gtc::PlantOptions o;
            o.dt = dt;
            measurementOptions(o, viscous, coulomb, coulomb_velocity, torque_limit, q_noise_std,
                               qd_noise_std, velocity, velocity_cutoff, delay_ticks, springs, seed);
            gtc::ElasticOptions e;
            e.stiffness = stiffness;
            e.damping = damping;
            e.motor_inertia = motor_inertia;
            e.motor_viscous = motor_viscous;
            e.motor_coulomb = motor_coulomb;
            e.shaped_inertia = shaped_inertia;
            e.torque_damping = torque_damping;
            e.torque_rate = torque_rate;
            e.torque_noise_std = torque_noise_std;
            choice("torque_derivative", torque_derivative, 1, "0 (filtered difference) or 1 (true)");
            e.torque_derivative = static_cast<gtc::TorqueDerivative>(torque_derivative);
            e.torque_derivative_cutoff = torque_derivative_cutoff;
            choice("position_sensor", position_sensor, 1, "0 (motor) or 1 (link)");
            e.position_sensor = static_cast<gtc::PositionSensor>(position_sensor);
            e.encoder_counts = encoder_counts;
            e.gear_ratio = gear_ratio;
            choice("integrator", integrator, 1, "0 (trapezoidal) or 1 (rk4)");
            e.integrator = static_cast<gtc::ElasticIntegrator>(integrator);
            e.substeps = substeps;
            e.max_step_omega = max_step_omega;
            new (self) gtc::ElasticPlant(robot, o, e);
          },
          "robot"_a, "dt"_a, "viscous"_a, "coulomb"_a, "coulomb_velocity"_a, "torque_limit"_a,
          "q_noise_std"_a, "qd_noise_std"_a, "velocity"_a, "velocity_cutoff"_a, "delay_ticks"_a,
          "springs"_a, "seed"_a, "stiffness"_a, "damping"_a, "motor_inertia"_a,
          "motor_viscous"_a, "motor_coulomb"_a, "shaped_inertia"_a, "torque_damping"_a,
          "torque_rate"_a, "torque_noise_std"_a, "torque_derivative"_a,
          "torque_derivative_cutoff"_a, "position_sensor"_a, "encoder_counts"_a, "gear_ratio"_a,
          "integrator"_a, "substeps"_a, "max_step_omega"_a, nb::keep_alive<1, 2>())
      .def(
          "reset",
          [](gtc::ElasticPlant& p, const In& q, const In& qd) {
            gtc::check::vector("q0", q, p.robot().nv());
            gtc::check::vector("qd0", qd, p.robot().nv());
            p.reset(q, qd);
          },
          "q"_a, "qd"_a,
          "start at (q, qd), the springs holding the link: theta = q + K_J^-1 (C qd + g)")
      .def(
          "reset_elastic",
          [](gtc::ElasticPlant& p, const In& q, const In& qd, const In& theta, const In& theta_d) {
            const int n = p.robot().nv();
            gtc::check::vector("q0", q, n);
            gtc::check::vector("qd0", qd, n);
            gtc::check::vector("theta0", theta, n);
            gtc::check::vector("theta_d0", theta_d, n);
            p.resetElastic(q, qd, theta, theta_d);
          },
          "q"_a, "qd"_a, "theta"_a, "theta_d"_a)
      .def_prop_ro("theta", [](const gtc::ElasticPlant& p) { return Vector(p.elastic()->theta); })
      .def_prop_ro("theta_d", [](const gtc::ElasticPlant& p) { return Vector(p.elastic()->theta_d); })
      .def_prop_ro("tau_J", [](const gtc::ElasticPlant& p) { return Vector(p.elastic()->tau_J); })
      .def_prop_ro("tau_m", [](const gtc::ElasticPlant& p) { return Vector(p.elastic()->tau_m); })
      .def_prop_ro("measured_torque",
                   [](const gtc::ElasticPlant& p) { return Vector(p.measuredTorque()); })
      .def_prop_ro("inner_steps", &gtc::ElasticPlant::innerSteps)
      .def_prop_ro("substeps", &gtc::ElasticPlant::substeps)
      .def_prop_ro("omega_max", &gtc::ElasticPlant::omegaMax);

  m.def(
      "spring_mode_frequency",
      [](const gtc::Robot& robot, const In& q, const In& stiffness, const In& motor_inertia) {
        const int n = robot.nv();
        gtc::check::vector("stiffness", stiffness, n);
        gtc::check::vector("motor_inertia", motor_inertia, n);
        return gtc::springModeFrequency(robot, q, stiffness, motor_inertia);
      },
      "robot"_a, "q"_a, "stiffness"_a, "motor_inertia"_a,
      "sqrt(lambda_max(K^1/2 (M(q)^-1 + B^-1) K^1/2)) [rad/s]: the stiffest spring mode at q");

  m.def(
      "rollout",
      [](gtc::PlantInterface& plant, gtc::JointController& ctrl, gtc::MomentumObserver* observer,
         const gtc::RowMatrixIn& q_des, const gtc::RowMatrixIn& qd_des,
         const gtc::RowMatrixIn& qdd_des, const gtc::RowMatrixIn& tau_ext, double max_error,
         bool log_lyapunov, int log_every) {
        const int n = plant.robot().nv();
        const auto T = q_des.rows();
        auto shape = [&](const char* name, const gtc::RowMatrixIn& a) {
          if (a.rows() != T || a.cols() != n)
            throw std::invalid_argument(std::string(name) + ": expected shape (" +
                                        std::to_string(T) + ", " + std::to_string(n) +
                                        "), got (" + std::to_string(a.rows()) + ", " +
                                        std::to_string(a.cols()) + ")");
        };
        shape("q_des", q_des);
        shape("qd_des", qd_des);
        shape("qdd_des", qdd_des);
        shape("tau_ext", tau_ext);
        if (ctrl.robot().nv() != n)
          throw std::invalid_argument("controller: expected a controller for " +
                                      std::to_string(n) + " joints, got " +
                                      std::to_string(ctrl.robot().nv()));
        if (log_every < 1)
          throw std::invalid_argument("log_every: expected a whole number >= 1, got " +
                                      std::to_string(log_every));
        gtc::RolloutOptions options;
        options.max_error = max_error;
        options.log_lyapunov = log_lyapunov;
        options.log_every = log_every;
        const bool elastic = plant.elastic() != nullptr;
        gtc::RolloutLog log(static_cast<int>(gtc::loggedTicks(T, log_every)), n, elastic);
        // the loop runs without the GIL on private copies of the controller
        // and observer: the objects passed in are shared by other threads
        // and are not changed
        const std::unique_ptr<gtc::JointController> own_ctrl = privateCopy(ctrl);
        std::optional<gtc::MomentumObserver> own_observer;
        if (observer) own_observer.emplace(*observer);
        auto* adaptive = dynamic_cast<gtc::AdaptiveController*>(&ctrl);
        if (adaptive) log.pi_hat.setZero(log.q.rows(), adaptive->parameters().size());
        {
          nb::gil_scoped_release release;
          gtc::rollout(plant, *own_ctrl, own_observer ? &*own_observer : nullptr, q_des, qd_des,
                       qdd_des, tau_ext, options, log);
        }
        const int k = log.ticks;
        nb::dict d;
        // the filled rows, handed to numpy without a copy (shrunk in place)
        auto put = [&](const char* name, gtc::RowMatrix& a) {
          a.conservativeResize(k, Eigen::NoChange);
          d[name] = nb::cast(std::move(a));
        };
        log.t.conservativeResize(k);
        log.V.conservativeResize(k);
        d["t"] = nb::cast(std::move(log.t));
        d["V"] = nb::cast(std::move(log.V));
        put("q", log.q);
        put("qd", log.qd);
        put("q_meas", log.q_meas);
        put("qd_meas", log.qd_meas);
        put("q_des", log.q_des);
        put("qd_des", log.qd_des);
        put("qdd_des", log.qdd_des);
        put("tau_cmd", log.tau_cmd);
        put("tau_applied", log.tau_applied);
        put("tau_ext", log.tau_ext);
        put("tau_ext_hat", log.tau_ext_hat);
        put("s", log.s);
        if (adaptive) {
          put("pi_hat", log.pi_hat);
          // the run's own step counts (the private copy's, from the controller's at the start)
          const auto& own = static_cast<const gtc::AdaptiveController&>(*own_ctrl);
          d["frozen_steps"] = own.frozenSteps() - adaptive->frozenSteps();
          d["adaptation_steps"] = own.adaptationSteps() - adaptive->adaptationSteps();
        }
        // the motor side of an elastic plant (None for a rigid one)
        for (auto [name, a] : {std::pair<const char*, gtc::RowMatrix*>{"theta", &log.theta},
                               {"theta_d", &log.theta_d}, {"tau_J", &log.tau_J},
                               {"tau_m", &log.tau_m}}) {
          if (elastic) put(name, *a);
          else d[name] = nb::none();
        }
        d["ticks"] = k;
        d["failure"] = gtc::toString(log.failure);
        d["failure_time"] = log.failure_time;
        d["failure_joint"] = log.failure_joint;
        d["failure_value"] = log.failure_value;
        d["failure_detail"] = log.failure == gtc::Failure::kController
                                  ? std::string(gtc::toString(static_cast<gtc::Status>(
                                        static_cast<int>(log.failure_value))))
                                  : std::string();
        d["saturated_ticks"] = log.saturated_ticks;
        d["saturated_ticks_per_joint"] = Eigen::VectorXi(plant.saturatedTicks());
        d["final_q"] = Vector(plant.q());
        d["final_qd"] = Vector(plant.qd());
        return d;
      },
      "plant"_a, "controller"_a, "observer"_a.none(), "q_des"_a, "qd_des"_a, "qdd_des"_a,
      "tau_ext"_a, "max_error"_a, "log_lyapunov"_a, "log_every"_a = 1);
}
