// gtc::Robot — an immutable model of a fixed-base arm.
//
// Built from a URDF (file or XML string) through urdfdom and Pinocchio, with
// three changes a controller wants:
//   - continuous joints become plain angle coordinates (nq = nv, the paper's
//     footnote 2), instead of Pinocchio's (cos, sin) form;
//   - named joints can be locked at given positions (e.g. gripper fingers);
//   - an end-effector frame is named once and checked.
// Supported joints: revolute, continuous, prismatic (fixed joints merge their
// links). A floating or planar joint, or a model without a movable joint, is a
// gtc::ModelError naming the joint.
//
// Physical consistency, per URDF link with inertial data (Wensing, Kim and
// Slotine, RA-L 2017): mass m > 0 and the rotational inertia about the CoM
// positive definite with principal moments obeying the triangle inequality
// (I1 + I2 > I3); together these say that the 4x4 pseudo-inertia
// [[tr(I)/2 1 - I, m c], [m c^T, m]] is positive definite. A link with mass 0
// and zero inertia is a massless frame and passes. By default a violation is
// a gtc::ModelError naming every failing link, its values and its condition;
// identified parameter sets that violate it on purpose can be loaded with
// PhysicalCheck::kWarn or kIgnore and keep the list (physicalViolations()).
#pragma once

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace gtc {

namespace detail {
// one joint of the kinematic tree as the recursive passes of
// tree_dynamics.cpp read it, built once per Robot from Pinocchio's model. The
// body frame is re-expressed (rotated by a constant P with P z = axis) so that
// every joint moves along or about its own z axis: the joint rotation is then
// a plane rotation and S^T f picks one component.
struct TreeJoint {
  int parent = -1;       // index of the parent joint, -1 for the base
  bool revolute = true;  // else prismatic
  Eigen::Matrix3d E;     // parent <- body rotation at q = 0 (P_parent^T R_0 P)
  Eigen::Vector3d p0;    // joint origin in the parent frame [m]
  double mass = 0.0;     // body mass [kg]
  Eigen::Vector3d c;     // centre of mass [m]
  Eigen::Vector3d h;     // first moment m c [kg m]
  Eigen::Matrix3d Ic;    // rotational inertia about the CoM [kg m^2]
  Eigen::Matrix3d Io;    // rotational inertia about the body origin [kg m^2]
};
}  // namespace detail

enum class JointKind : int { kRevolute = 0, kContinuous = 1, kPrismatic = 2 };

// what a physically inconsistent link does at load
enum class PhysicalCheck : int {
  kCheck = 0,   // refuse the model (gtc::ModelError)
  kWarn = 1,    // load it and list the violations (the Python layer warns once)
  kIgnore = 2,  // load it and list the violations, silently
};

// one link that is not physically consistent: its first violated condition
struct LinkViolation {
  std::string link;
  std::string condition;      // "mass > 0", "rotational inertia positive definite"
                              // or "triangle inequality I1 + I2 > I3"
  double mass = 0.0;          // [kg]
  Eigen::Vector3d principal;  // principal moments about the CoM, ascending [kg m^2]
  std::string message() const;
};

struct RobotOptions {
  // joints to remove from the model, held at locked_positions (same length;
  // empty means 0 [rad or m] for each)
  std::vector<std::string> locked_joints;
  std::vector<double> locked_positions;
  // end-effector frame; empty means the link moved by the last joint
  std::string ee_frame;
  // reflected rotor inertia per joint [kg m^2 or kg], added to diag(M);
  // empty means zero, one value applies to every joint
  Eigen::VectorXd armature;
  // physically inconsistent links: refused by default
  PhysicalCheck physical = PhysicalCheck::kCheck;
};

class Robot {
 public:
  // throw gtc::FileNotFound, gtc::ModelError or std::invalid_argument
  static Robot fromUrdfFile(const std::string& path, const RobotOptions& options = {});
  static Robot fromUrdfString(const std::string& xml, const RobotOptions& options = {});

  const pinocchio::Model& model() const noexcept { return model_; }
  const std::string& name() const noexcept { return name_; }
  int nv() const noexcept { return model_.nv; }
  int nq() const noexcept { return model_.nq; }

  // one entry per coordinate, in coordinate order
  const std::vector<std::string>& jointNames() const noexcept { return joint_names_; }
  const std::vector<JointKind>& jointKinds() const noexcept { return joint_kinds_; }
  // position limits [rad or m] (+-inf for continuous joints), velocity
  // limits [rad/s or m/s], torque limits [Nm or N], as in the URDF
  const Eigen::VectorXd& positionLower() const noexcept { return model_.lowerPositionLimit; }
  const Eigen::VectorXd& positionUpper() const noexcept { return model_.upperPositionLimit; }
  const Eigen::VectorXd& velocityLimit() const noexcept { return model_.upperVelocityLimit; }
  const Eigen::VectorXd& torqueLimit() const noexcept { return model_.upperEffortLimit; }
  const Eigen::VectorXd& armature() const noexcept { return model_.armature; }

  // sum of all link masses [kg] (the fixed base included)
  double totalMass() const noexcept;

  // the URDF links that are not physically consistent (empty for a physical
  // model; filled only when loaded with kWarn or kIgnore)
  const std::vector<LinkViolation>& physicalViolations() const noexcept { return violations_; }

  pinocchio::FrameIndex eeFrame() const noexcept { return ee_frame_; }
  const std::string& eeFrameName() const noexcept { return model_.frames[ee_frame_].name; }
  // index of a frame by name; throws gtc::ModelError if there is none
  pinocchio::FrameIndex frameId(const std::string& name) const;
  std::vector<std::string> frameNames() const;
  // the model as the fast recursive passes read it (one entry per joint, in
  // coordinate order)
  const std::vector<detail::TreeJoint>& tree() const noexcept { return tree_; }

 private:
  Robot() = default;
  static Robot build(const std::string& source_name, const std::string& xml,
                     const RobotOptions& options);

  pinocchio::Model model_;
  std::string name_;
  std::vector<std::string> joint_names_;
  std::vector<JointKind> joint_kinds_;
  pinocchio::FrameIndex ee_frame_ = 0;
  std::vector<LinkViolation> violations_;
  std::vector<detail::TreeJoint> tree_;
};

}  // namespace gtc
