// The regressor of the passivity form of the inverse dynamics:
//
//   Y(q, qd, qd_ref, qdd_ref) theta = M(q) qdd_ref + C(q, qd) qd_ref + g(q)   [+ extra columns]
//
// with the Christoffel C (the C of gtc::passivityTorque), so that an adaptive
// law built on Y keeps the skew-symmetry of M_dot - 2C and with it passivity.
// theta holds, per body b (the link moved by joint b + 1, fixed links merged),
// the ten standard inertial parameters in Pinocchio's toDynamicParameters order
//
//   pi_b = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)
//
// (m [kg], c the centre of mass [m] and I [kg m^2] the rotational inertia about
// the body origin, all in the body frame), then optional extra columns:
//   armature: a_j qdd_ref_j                                  (nv columns)
//   friction: fv_j qd_ref_j, then fc_j tanh(qd_ref_j / v_c)  (2 nv columns)
// The friction columns use the reference velocity: a compensation F(qd_ref) of
// any monotonic plant friction F(qd) adds the dissipation s^T (F(qd_ref) - F(qd))
// <= 0 to the closed loop (s = qd - qd_ref).
//
// One recursive pass. Per body, the force f_b = I_b ar_b + B_b(v_b) vr_b of the
// passivity pass (Echeandia and Wensing's body Coriolis matrix B) is linear in
// pi_b: f_b = A_b(v_b, vr_b, ar_b) pi_b with a 6 x 10 matrix A_b. Then
//   Y = sum_b J_b^T A_b        (J_b: the body Jacobian of body b, body frame)
// i.e. row j of block b is (S_j seen in body b)^T A_b for every joint j that
// supports b. passivityRegressorProducts gives Y theta and Y^T s in O(n)
// without forming Y or A_b, on gtc's own recursive passes (tree_dynamics.cpp):
// Y theta is the passivity pass with the forces f_b = A_b theta_b, and block b
// of Y^T s is y_b = A_b^T u_b, u_b = J_b s the velocity s gives body b, i.e.
// the 10-vector with y_b^T pi = u_b^T f_b(pi) for every pi, written out per
// body in regressor.cpp (a few cross products instead of the 6 x 10 matrix).
//
// Every function is noexcept and allocation-free once its RegressorWorkspace
// is built; statuses as in dynamics.hpp (kInvalidSize: outputs untouched;
// kNonFinite: outputs set to zero). Supported joints are 1-DoF (gtc::Robot).
#pragma once

#include "gtc/dynamics.hpp"

#include <Eigen/Core>
#include <Eigen/StdVector>
#include <vector>

namespace gtc {

// which extra columns follow the 10 N body columns
struct RegressorColumns {
  bool armature = false;          // nv columns: qdd_ref_j
  bool friction = false;          // 2 nv columns: qd_ref_j, then tanh(qd_ref_j / coulomb_velocity)
  double coulomb_velocity = 0.01; // [rad/s] the smooth zone of the Coulomb column, > 0

  // the number of columns for a robot: 10 N + nv armature + 2 nv friction
  int count(const Robot& robot) const noexcept;
};

// the number of bodies N (one per joint)
inline int numBodies(const Robot& robot) noexcept { return robot.model().njoints - 1; }

// theta for the robot's own model: pi per body, then the robot's armature
// (if columns.armature) and zeros for friction (if columns.friction). Allocates.
Eigen::VectorXd inertialParameters(const Robot& robot, const RegressorColumns& columns = {});

// the 4x4 pseudo-inertia P = [[Sigma, h], [h^T, m]] of pi (10,), Sigma =
// tr(I)/2 1 - I: the parameters are physically consistent exactly when P is
// positive definite (Wensing, Kim, Slotine 2017); and its inverse map
Eigen::Matrix4d pseudoInertia(const Eigen::Ref<const Eigen::Matrix<double, 10, 1>>& pi) noexcept;
Eigen::Matrix<double, 10, 1> parametersOfPseudoInertia(const Eigen::Matrix4d& P) noexcept;

// the nearest physically consistent parameters (10 N,) with the same masses and
// centres of mass: per body, the second moment about the centre of mass,
// Sigma_c = Sigma - h h^T / m (positive definite exactly when P is), has its
// eigenvalues raised to at least min_eigenvalue [kg m^2] (the projection onto
// {Sigma_c >= min_eigenvalue 1} in the Frobenius norm); other bodies are kept.
// The floor is a small correction: Sigma_c >= m r^2 1 spreads the mass at least
// r (RMS) from the centre of mass along every axis, so a body it raises must keep
// r = sqrt(min_eigenvalue / m) <= max_radius [m] (kMaxRadiusOfGyration, 1 m:
// more than any arm link's; 1e-4 kg m^2 on a 0.65 kg link is 1.2 cm), else
// refused. Throws std::invalid_argument for a body with m <= 0, a wrong size or
// that floor. Allocates.
constexpr double kMaxRadiusOfGyration = 1.0;  // [m]
Eigen::VectorXd nearestPhysical(const Eigen::VectorXd& pi, double min_eigenvalue,
                                double max_radius = kMaxRadiusOfGyration);

using Matrix6x10 = Eigen::Matrix<double, 6, 10>;

// everything mutable the regressor calls touch; one per thread
class RegressorWorkspace {
 public:
  explicit RegressorWorkspace(const Robot& robot);

  // passivityRegressor (Pinocchio's joint visitors)
  pinocchio::Data data;                                       // liMi, oMi, v, joints
  std::vector<pinocchio::Motion> vr, ar;                      // per joint [body frame]
  std::vector<Matrix6x10, Eigen::aligned_allocator<Matrix6x10>> A;  // f_b = A_b pi_b
  Eigen::Matrix<double, 6, Eigen::Dynamic> S_world;           // (6, nv) joint axes, world frame
  Eigen::VectorXd ones;                                       // (nv,)
  // passivityRegressorProducts (gtc's recursive passes, tree_dynamics.cpp): the
  // body states of the passes in their tree frames (joint axis along z), and per body
  Workspace tree;
  std::vector<Eigen::Vector3d> s_linear, s_angular;  // u_b, the velocity s gives the body [tree frame]
  std::vector<Eigen::Matrix3d> frame;                // Pinocchio's body frame <- the tree frame (constant)
  std::vector<char> rotated;                         // frame is not the identity
};

// Y, shape (nv, columns.count(robot))
Status passivityRegressor(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                          const VectorIn& qd, const VectorIn& qd_ref, const VectorIn& qdd_ref,
                          MatrixOut Y, const RegressorColumns& columns = {}) noexcept;

// tau = Y theta, (nv,), and Y^T s, (columns.count(robot),), in one O(n) pass
Status passivityRegressorProducts(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                                  const VectorIn& qd, const VectorIn& qd_ref,
                                  const VectorIn& qdd_ref, const VectorIn& theta,
                                  const VectorIn& s, VectorOut tau, VectorOut Yt_s,
                                  const RegressorColumns& columns = {}) noexcept;

// the throwing side, for setup code and the binding (messages name the argument)
namespace checked {
void passivityRegressor(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                        const VectorIn& qd, const VectorIn& qd_ref, const VectorIn& qdd_ref,
                        MatrixOut Y, const RegressorColumns& columns = {});
void passivityRegressorProducts(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                                const VectorIn& qd, const VectorIn& qd_ref,
                                const VectorIn& qdd_ref, const VectorIn& theta, const VectorIn& s,
                                VectorOut tau, VectorOut Yt_s, const RegressorColumns& columns = {});
}  // namespace checked

}  // namespace gtc
