// Building a gtc::Robot from a URDF: parse with urdfdom, rewrite joint types
// for a controller, build with Pinocchio, lock joints, name the end effector.
#include "gtc/robot.hpp"

#include "gtc/errors.hpp"

#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>

#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

namespace gtc {
namespace {

// collects urdfdom's error messages instead of printing them, so that a bad
// file is reported in the exception and nowhere else
class CollectingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

std::mutex& parserMutex() {
  static std::mutex m;  // console_bridge's handler is process-global
  return m;
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

const char* urdfTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

urdf::ModelInterfaceSharedPtr parseUrdf(const std::string& source, const std::string& xml) {
  // well-formed XML first: tinyxml2 names the line of the problem
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw ModelError(source + ": malformed XML: " + doc.ErrorStr());
  }
  std::lock_guard<std::mutex> lock(parserMutex());
  CollectingHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr tree = urdf::parseURDF(xml);
  console_bridge::restorePreviousOutputHandler();
  // urdfdom may log an error (e.g. an unreadable <inertial>) and still return
  // a model without that element: a dropped part is an error too
  if (!tree || !handler.messages.empty()) {
    throw ModelError(source + ": not a valid URDF" +
                     (handler.messages.empty() ? std::string() : ": " + handler.messages));
  }
  return tree;
}

// per link: mass > 0, rotational inertia about the CoM positive definite,
// triangle inequality of its principal moments; massless frames pass
std::vector<LinkViolation> inconsistentLinks(const urdf::ModelInterface& tree) {
  std::vector<LinkViolation> out;
  for (const auto& [name, link] : tree.links_) {
    if (!link->inertial) continue;
    const urdf::Inertial& in = *link->inertial;
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    LinkViolation v;
    v.link = name;
    v.mass = in.mass;
    v.principal.setConstant(NAN);
    if (in.mass == 0.0 && I.isZero(0.0)) continue;  // a massless frame
    if (I.allFinite()) {
      v.principal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I, Eigen::EigenvaluesOnly).eigenvalues();
    }
    const Eigen::Vector3d& p = v.principal;  // ascending
    if (!(in.mass > 0.0) || !std::isfinite(in.mass))
      v.condition = "mass > 0";
    else if (!p.allFinite() || !(p[0] > 0.0))
      v.condition = "rotational inertia positive definite";
    else if (!(p[0] + p[1] > p[2]))
      v.condition = "triangle inequality I1 + I2 > I3";
    else
      continue;
    out.push_back(v);
  }
  return out;
}

// inertial values M(q) can be computed from: every number finite and the mass,
// first moment m |c| and second moment m |c|^2 + |I| about the link origin at
// most kMaxInertial, so that their products with the lever arms of an arm stay
// finite (sqrt of the double range is about 1.3e154); throws naming the link
constexpr double kMaxInertial = 1e150;

void checkInertialMagnitudes(const std::string& source, const urdf::ModelInterface& tree) {
  for (const auto& [name, link] : tree.links_) {
    if (!link->inertial) continue;
    const urdf::Inertial& in = *link->inertial;
    const urdf::Vector3& c = in.origin.position;
    const double I = std::max({std::abs(in.ixx), std::abs(in.iyy), std::abs(in.izz),
                               std::abs(in.ixy), std::abs(in.ixz), std::abs(in.iyz)});
    const double c2 = c.x * c.x + c.y * c.y + c.z * c.z;
    const double m = std::abs(in.mass);
    const double values[] = {m, I, m * std::sqrt(c2), m * c2 + I, c.x, c.y, c.z};
    bool ok = true;
    for (double v : values) ok = ok && std::isfinite(v) && std::abs(v) <= kMaxInertial;
    if (ok) continue;
    std::ostringstream os;
    os << source << ": link '" << name
       << "': inertial values not finite or too large for M(q) (mass " << in.mass
       << " kg, origin xyz (" << c.x << ", " << c.y << ", " << c.z << ") m, inertia up to " << I
       << " kg m^2): expected mass, |mass * origin| and mass * |origin|^2 + inertia <= "
       << kMaxInertial << ", beyond which M(q) overflows";
    throw ModelError(os.str());
  }
}

// bytes of physical memory (the cgroup's limit if lower); 0 if unknown
double physicalMemory() {
  double bytes = 0.0;
#if defined(__unix__) || defined(__APPLE__)
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages > 0 && page > 0) bytes = static_cast<double>(pages) * static_cast<double>(page);
#endif
  std::ifstream cgroup("/sys/fs/cgroup/memory.max");
  double limit = 0.0;
  if (cgroup >> limit && limit > 0.0 && (bytes == 0.0 || limit < bytes)) bytes = limit;
  return bytes;
}

// every workspace builds a pinocchio::Data, whose constructor allocates and
// zeroes four (nv, nv, nv) tensors (then freed, see Workspace): refuse a
// model for which that alone cannot fit, instead of meeting the OOM killer
void checkDataFits(const std::string& source, int nv) {
  const double need = 32.0 * nv * static_cast<double>(nv) * nv;
  const double have = physicalMemory();
  if (have > 0.0 && need > have) {
    std::ostringstream os;
    os.precision(3);
    os << source << ": " << nv << " joints: building Pinocchio's Data for this model allocates "
       << need / 1e9 << " GB (four (nv, nv, nv) tensors of second-order derivatives), more than the "
       << have / 1e9 << " GB of physical memory";
    throw ModelError(os.str());
  }
}

// the tree as tree_dynamics.cpp reads it. Every joint here is a 1-DoF
// revolute or prismatic joint (checked by build); its axis is read from
// Pinocchio's motion subspace S, and the joint transform the passes assume is
// checked against Pinocchio's at one angle, so that a joint type this code
// does not know is refused instead of simulated wrongly.
std::vector<gtc::detail::TreeJoint> treeJoints(const std::string& source,
                                          const pinocchio::Model& model) {
  using Eigen::Matrix3d;
  using Eigen::Vector3d;
  const auto njoints = static_cast<pinocchio::JointIndex>(model.njoints);
  std::vector<Matrix3d> P(njoints, Matrix3d::Identity());  // body frame' = body frame P
  std::vector<gtc::detail::TreeJoint> tree;
  for (pinocchio::JointIndex i = 1; i < njoints; ++i) {
    const std::string joint = source + ": joint '" + model.names[i] + "'";
    if (model.idx_vs[i] != static_cast<int>(i) - 1)
      throw ModelError(joint + ": coordinates are not in joint order");
    auto jdata = model.joints[i].createData();
    const double q_test = 0.7;
    model.joints[i].calc(jdata, Eigen::VectorXd::Constant(1, q_test));
    const Eigen::Matrix<double, 6, 1> S = jdata.S().matrix();  // (linear; angular)
    gtc::detail::TreeJoint t;
    t.revolute = S.head<3>().norm() == 0.0;
    const Vector3d axis = t.revolute ? Vector3d(S.tail<3>()) : Vector3d(S.head<3>());
    P[i] = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis).toRotationMatrix();
    // the transform the passes assume: a rotation about the axis, or a
    // translation along it
    const pinocchio::SE3 M = jdata.M();
    const Matrix3d Rz = Eigen::AngleAxisd(q_test, Vector3d::UnitZ()).toRotationMatrix();
    const bool one_axis = S.head<3>().norm() == 0.0 || S.tail<3>().norm() == 0.0;
    const bool rotation_ok =
        t.revolute ? (M.rotation() - P[i] * Rz * P[i].transpose()).norm() < 1e-12
                   : (M.rotation() - Matrix3d::Identity()).norm() < 1e-12;
    const bool translation_ok = t.revolute ? M.translation().norm() < 1e-12
                                           : (M.translation() - q_test * axis).norm() < 1e-12;
    if (std::abs(axis.norm() - 1.0) > 1e-12 || !one_axis || !rotation_ok || !translation_ok)
      throw ModelError(joint + ": not a revolute or prismatic joint about a unit axis (" +
                       model.joints[i].shortname() + ")");
    const auto parent = model.parents[i];
    t.parent = static_cast<int>(parent) - 1;
    const pinocchio::SE3& X = model.jointPlacements[i];
    t.E = P[parent].transpose() * X.rotation() * P[i];
    t.p0 = P[parent].transpose() * X.translation();
    const pinocchio::Inertia& I = model.inertias[i];
    t.mass = I.mass();
    t.c = P[i].transpose() * I.lever();
    t.h = t.mass * t.c;
    t.Ic = P[i].transpose() * I.inertia().matrix() * P[i];
    t.Io = t.Ic + t.mass * (t.c.squaredNorm() * Matrix3d::Identity() - t.c * t.c.transpose());
    tree.push_back(t);
  }
  return tree;
}

}  // namespace

std::string LinkViolation::message() const {
  std::ostringstream os;
  os << "link '" << link << "' violates " << condition << ": mass = " << mass
     << " kg, principal moments of inertia about the CoM (" << principal[0] << ", " << principal[1]
     << ", " << principal[2] << ") kg m^2";
  return os.str();
}

Robot Robot::fromUrdfFile(const std::string& path, const RobotOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileNotFound("URDF file not found or not readable: '" + path + "'");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return build("'" + path + "'", buffer.str(), options);
}

Robot Robot::fromUrdfString(const std::string& xml, const RobotOptions& options) {
  return build("URDF string", xml, options);
}

Robot Robot::build(const std::string& source, const std::string& xml,
                   const RobotOptions& options) {
  urdf::ModelInterfaceSharedPtr tree = parseUrdf(source, xml);

  // joint types: refuse what a fixed-base arm controller cannot use, and turn
  // continuous joints into revolute ones without position limits
  const double inf = std::numeric_limits<double>::infinity();
  std::map<std::string, JointKind> kinds;
  for (auto& [name, joint] : tree->joints_) {
    // a moving joint needs a direction: a zero axis gives a singular M(q)
    const urdf::Vector3& a = joint->axis;
    const double axis_norm = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
    if (joint->type != urdf::Joint::FIXED && joint->type != urdf::Joint::FLOATING &&
        !(std::isfinite(axis_norm) && axis_norm > 0.0)) {
      std::ostringstream os;
      os << source << ": joint '" << name << "': axis xyz (" << a.x << ", " << a.y << ", " << a.z
         << "): expected a finite non-zero direction";
      throw ModelError(os.str());
    }
    // limits Pinocchio can hold: effort and velocity >= 0, lower <= upper
    const auto& lim = joint->limits;
    if (lim && joint->type != urdf::Joint::FIXED &&
        (!(lim->effort >= 0.0) || !(lim->velocity >= 0.0) ||
         (joint->type != urdf::Joint::CONTINUOUS && !(lim->lower <= lim->upper)))) {
      std::ostringstream os;
      os << source << ": joint '" << name << "': limit effort " << lim->effort << ", velocity "
         << lim->velocity << ", lower " << lim->lower << ", upper " << lim->upper
         << ": expected effort >= 0, velocity >= 0 and lower <= upper";
      throw ModelError(os.str());
    }
    switch (joint->type) {
      case urdf::Joint::REVOLUTE: kinds[name] = JointKind::kRevolute; break;
      case urdf::Joint::PRISMATIC: kinds[name] = JointKind::kPrismatic; break;
      case urdf::Joint::FIXED: break;
      case urdf::Joint::CONTINUOUS:
        kinds[name] = JointKind::kContinuous;
        joint->type = urdf::Joint::REVOLUTE;
        if (!joint->limits) {
          joint->limits = std::make_shared<urdf::JointLimits>();
          joint->limits->effort = inf;
          joint->limits->velocity = inf;
        }
        joint->limits->lower = -inf;
        joint->limits->upper = inf;
        break;
      case urdf::Joint::FLOATING:
        throw ModelError(source + ": joint '" + name +
                         "' is floating: gtc models fixed-base arms only (no floating base)");
      default:
        throw ModelError(source + ": joint '" + name + "' has type '" +
                         urdfTypeName(joint->type) +
                         "', which is not supported (revolute, continuous, prismatic, fixed)");
    }
  }

  // finite inertial values of a size M(q) can hold (whatever `physical` says)
  checkInertialMagnitudes(source, *tree);

  // physical consistency of every link, before anything is built from it
  std::vector<LinkViolation> violations = inconsistentLinks(*tree);
  if (!violations.empty() && options.physical == PhysicalCheck::kCheck) {
    std::string text;
    for (const auto& v : violations) text += (text.empty() ? "" : "; ") + v.message();
    throw ModelError(source + ": not physically consistent: " + text +
                     " (an identified parameter set may violate this: load it with physical='warn' "
                     "or 'ignore')");
  }

  pinocchio::Model full;
  pinocchio::urdf::buildModel(tree, full, /*verbose=*/false, /*mimic=*/false);

  // lock the named joints at their positions
  Robot robot;
  if (!options.locked_positions.empty() &&
      options.locked_positions.size() != options.locked_joints.size()) {
    std::ostringstream os;
    os << "locked_positions: expected " << options.locked_joints.size()
       << " values (one per locked joint), got " << options.locked_positions.size();
    throw std::invalid_argument(os.str());
  }
  if (options.locked_joints.empty()) {
    robot.model_ = full;
  } else {
    std::vector<std::string> movable(full.names.begin() + 1, full.names.end());
    std::vector<pinocchio::JointIndex> ids;
    Eigen::VectorXd q_ref = pinocchio::neutral(full);
    for (std::size_t k = 0; k < options.locked_joints.size(); ++k) {
      const std::string& name = options.locked_joints[k];
      if (!full.existJointName(name)) {
        throw ModelError("locked_joints: no movable joint named '" + name +
                         "'; movable joints are " + joinNames(movable));
      }
      const pinocchio::JointIndex id = full.getJointId(name);
      ids.push_back(id);
      const double value = options.locked_positions.empty() ? 0.0 : options.locked_positions[k];
      if (!std::isfinite(value)) {
        std::ostringstream os;
        os << "locked_positions[" << k << "]: expected a finite value, got " << value;
        throw std::invalid_argument(os.str());
      }
      q_ref[full.idx_qs[id]] = value;
    }
    pinocchio::buildReducedModel(full, ids, q_ref, robot.model_);
  }
  pinocchio::Model& model = robot.model_;

  if (model.nv == 0) throw ModelError(source + ": the model has no movable joint");
  checkDataFits(source, model.nv);
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i) {
    if (model.nqs[i] != 1 || model.nvs[i] != 1) {
      throw ModelError(source + ": joint '" + model.names[i] + "' is not a 1-DoF joint");
    }
    robot.joint_names_.push_back(model.names[i]);
    robot.joint_kinds_.push_back(kinds.at(model.names[i]));
  }

  // armature (reflected rotor inertia), added by Pinocchio to diag(M)
  if (options.armature.size() > 0) {
    // one value is broadcast to every joint
    const Eigen::VectorXd armature =
        options.armature.size() == 1 ? Eigen::VectorXd::Constant(model.nv, options.armature[0])
                                     : options.armature;
    check::size("armature", armature.size(), model.nv);
    for (Eigen::Index i = 0; i < armature.size(); ++i) {
      const double a = armature[i];
      if (!std::isfinite(a) || a < 0.0) {
        std::ostringstream os;
        os << "armature[" << i << "]: expected a finite value >= 0, got " << a;
        throw std::invalid_argument(os.str());
      }
    }
    model.armature = armature;
  }

  // end-effector frame: named, or the link moved by the last joint
  if (options.ee_frame.empty()) {
    const auto last = static_cast<pinocchio::JointIndex>(model.njoints - 1);
    for (pinocchio::FrameIndex f = 0; f < model.frames.size(); ++f) {
      if (model.frames[f].type == pinocchio::BODY && model.frames[f].parentJoint == last) {
        robot.ee_frame_ = f;
        break;
      }
    }
  } else {
    robot.ee_frame_ = robot.frameId(options.ee_frame);
  }
  robot.name_ = tree->getName();
  robot.violations_ = std::move(violations);
  robot.tree_ = treeJoints(source, model);
  return robot;
}

double Robot::totalMass() const noexcept {
  double m = 0.0;
  for (const auto& inertia : model_.inertias) m += inertia.mass();
  return m;
}

pinocchio::FrameIndex Robot::frameId(const std::string& name) const {
  if (!model_.existFrame(name)) {
    throw ModelError("frame: no frame named '" + name + "'; frames are " +
                     joinNames(frameNames()));
  }
  return model_.getFrameId(name);
}

std::vector<std::string> Robot::frameNames() const {
  std::vector<std::string> names;
  for (const auto& f : model_.frames) names.push_back(f.name);
  return names;
}

}  // namespace gtc
