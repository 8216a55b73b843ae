// Rigid-body dynamics of eq. (1), M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext,
// as the terms a passivity-based controller needs.
//
// Every function here is noexcept and allocation-free once its Workspace is
// built: it checks sizes and finiteness and returns a gtc::Status.
//   - kInvalidSize: an input or output has the wrong size; outputs untouched;
//   - kNonFinite: an input holds NaN or inf; outputs set to zero;
//   - kInvalidFrame: the frame index is out of range; outputs untouched;
//   - kNonFiniteResult: the inputs are finite but the result is not (an
//     overflow, e.g. q = 1e308); the output holds those non-finite values.
// Units: SI, angles in rad. Vectors are (nv,), matrices (nv, nv), Jacobians (6, nv).
#pragma once

#include "gtc/robot.hpp"
#include "gtc/status.hpp"

#include <pinocchio/multibody/data.hpp>

#include <Eigen/Core>
#include <vector>

namespace gtc {

using VectorIn = Eigen::Ref<const Eigen::VectorXd>;
using VectorOut = Eigen::Ref<Eigen::VectorXd>;
using MatrixOut = Eigen::Ref<Eigen::MatrixXd>;
using Vector6Out = Eigen::Ref<Eigen::Matrix<double, 6, 1>>;

// where a frame Jacobian is expressed (Pinocchio's names): LOCAL, WORLD, or
// LOCAL_WORLD_ALIGNED (origin at the frame, axes of the world)
using ReferenceFrame = pinocchio::ReferenceFrame;

namespace detail {
// one body's state in the recursive passes of tree_dynamics.cpp (body frame,
// joint axis along z; see gtc::detail::TreeJoint)
struct TreeBody {
  Eigen::Matrix3d R;            // parent <- body rotation at q
  Eigen::Vector3d p;            // body origin in the parent frame [m]
  Eigen::Vector3d w, v;         // angular and linear velocity
  Eigen::Vector3d wr;           // angular reference velocity
  Eigen::Vector3d alpha, a;     // reference acceleration, angular and linear
  Eigen::Vector3d F, N;         // body force and moment about the origin
  double m = 0.0;               // composite inertia: mass,
  Eigen::Vector3d h;            // first moment,
  Eigen::Matrix3d Io;           // rotational inertia about the origin
};
}  // namespace detail

// everything mutable that the dynamics calls touch; built once per Robot.
// Not shareable between threads (one Workspace per thread).
class Workspace {
 public:
  explicit Workspace(const Robot& robot);

  // Pinocchio's Data, without its second-order derivative tensors (freed:
  // 32 nv^3 bytes; an algorithm that needs them needs a Data of its own)
  pinocchio::Data data;
  // gtc's own recursive passes (passivityTorque, massMatrix,
  // forwardDynamicsCholesky, the elastic plant)
  std::vector<detail::TreeBody> bodies;         // one per joint
  Eigen::MatrixXd H;                            // (nv, nv) M(q), then its L^T D L
  Eigen::VectorXd d_inv;                        // (nv,) D^-1 of H = L^T D L
  Eigen::VectorXd bias;                         // (nv,) C(q, qd) qd + g(q)
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;  // (6, nv)
  Eigen::VectorXd zero;                         // (nv,) zeros
};

// M(q) [kg m^2], symmetric, armature on the diagonal (the CRBA on gtc's own
// passes, tree_dynamics.cpp; equal to Pinocchio's to rounding)
Status massMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, MatrixOut M) noexcept;

// C(q, qd) in the Christoffel form: C qd is the Coriolis/centrifugal torque
// and M_dot - 2C is skew-symmetric
Status coriolisMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                      MatrixOut C) noexcept;

// g(q) [Nm]
Status gravity(const Robot& robot, Workspace& ws, const VectorIn& q, VectorOut g) noexcept;

// tau = M(q) qdd + C(q, qd) qd + g(q) (Pinocchio's RNEA, armature included)
Status inverseDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& qdd, VectorOut tau) noexcept;

// qdd = M(q)^-1 (tau - C(q, qd) qd - g(q)) (Pinocchio's ABA, armature included)
Status forwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& tau, VectorOut qdd) noexcept;

// the same qdd by factoring M instead of ABA: M(q) by the CRBA, M = L^T D L
// (visiting only the entries the kinematic tree leaves non-zero), the bias
// C(q, qd) qd + g(q) from one RNEA pass at qdd = 0, then two triangular
// solves; gtc's own passes for trees of 1-DoF joints (tree_dynamics.cpp).
// Equal to forwardDynamics to rounding; for 7-joint arms it is cheaper
// (benchmarks/RESULTS.md).
Status forwardDynamicsCholesky(const Robot& robot, Workspace& ws, const VectorIn& q,
                               const VectorIn& qd, const VectorIn& tau, VectorOut qdd) noexcept;

// the passivity form of the inverse dynamics, in one O(n) recursive pass:
//     tau = M(q) qdd_ref + C(q, qd) qd_ref + g(q)
// with the Christoffel C, without forming M or C (Niemeyer and Slotine's
// Newton-Euler form, with the body Coriolis matrix of Echeandia and Wensing
// 2021). With qd_ref = qd it equals inverseDynamics(q, qd, qdd_ref).
Status passivityTorque(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& qd_ref, const VectorIn& qdd_ref, VectorOut tau) noexcept;

// world position of a frame's origin [m]
Status framePosition(const Robot& robot, Workspace& ws, const VectorIn& q,
                     pinocchio::FrameIndex frame, Eigen::Ref<Eigen::Vector3d> p) noexcept;

// J(q) of a frame, (6, nv), rows (linear; angular)
Status frameJacobian(const Robot& robot, Workspace& ws, const VectorIn& q,
                     pinocchio::FrameIndex frame, ReferenceFrame reference, MatrixOut J) noexcept;

// J_dot(q, qd) qd of a frame: the time derivative of J(q) qd at qdd = 0, in
// the same reference as frameJacobian (for LOCAL_WORLD_ALIGNED: the classical
// acceleration of the frame origin and the angular acceleration)
Status frameJdotQd(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                   pinocchio::FrameIndex frame, ReferenceFrame reference,
                   Vector6Out jdot_qd) noexcept;

// the throwing side of the same calls, for setup code and the Python binding:
// sizes and finiteness are checked with messages that name the argument; a
// non-finite result throws gtc::NonFiniteResult
namespace checked {
void massMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, MatrixOut M);
void coriolisMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                    MatrixOut C);
void gravity(const Robot& robot, Workspace& ws, const VectorIn& q, VectorOut g);
void inverseDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& qdd, VectorOut tau);
void passivityTorque(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& qd_ref, const VectorIn& qdd_ref, VectorOut tau);
void forwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& tau, VectorOut qdd);
void framePosition(const Robot& robot, Workspace& ws, const VectorIn& q,
                   pinocchio::FrameIndex frame, Eigen::Ref<Eigen::Vector3d> p);
void frameJacobian(const Robot& robot, Workspace& ws, const VectorIn& q,
                   pinocchio::FrameIndex frame, ReferenceFrame reference, MatrixOut J);
void frameJdotQd(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                 pinocchio::FrameIndex frame, ReferenceFrame reference, Vector6Out jdot_qd);
}  // namespace checked

}  // namespace gtc
