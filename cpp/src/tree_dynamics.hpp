// Internal to the library: recursive dynamics passes written for gtc's trees
// of 1-DoF joints (gtc::Robot::tree()), used by passivityTorque, massMatrix
// and forwardDynamicsCholesky (dynamics.cpp) and by the elastic plant. They do Pinocchio's work
// without its joint-type dispatch: every joint moves about or along its
// body's z axis, so a joint rotation is a plane rotation and S^T f is one
// component. About twice as fast as Pinocchio's passes on 7-joint arms
// (benchmarks/RESULTS.md).
//
// Featherstone, Rigid Body Dynamics Algorithms (2008): the RNEA (ch. 5), the
// CRBA and the L^T D L factorisation with branch-induced sparsity (ch. 6);
// the passivity form of the RNEA as in dynamics.cpp. Each is tested against
// Pinocchio (cpp/tests/test_dynamics.cpp, test_forward_dynamics.cpp).
//
// Nothing here checks its arguments or allocates: the callers in dynamics.cpp
// check sizes and finiteness first.
#pragma once

#include "gtc/dynamics.hpp"

namespace gtc::detail {

// the joint transforms at q: ws.bodies[k].R, .p (a pass of its own: the
// libm calls for sin and cos would spill the passes' vector registers)
void treeKinematics(const Robot& robot, Workspace& ws, const VectorIn& q) noexcept;

// after treeKinematics: tau = M(q) qdd_ref + C(q, qd) qd_ref + g(q) without
// the armature term (the caller adds armature .* qdd_ref)
void treePassivity(const Robot& robot, Workspace& ws, const VectorIn& qd, const VectorIn& qd_ref,
                   const VectorIn& qdd_ref, VectorOut tau) noexcept;

// after treeKinematics: M(q) with the armature, in ws.H; only the diagonal
// and the entries H(i, k) with i an ancestor of k (upper triangle) are written
void treeMassMatrix(const Robot& robot, Workspace& ws) noexcept;

// after treeKinematics: bias = C(q, qd) qd + g(q) (the passivity pass at
// qd_ref = qd and qdd_ref = 0, with the terms that vanish there left out) and
// M(q) in ws.H as treeMassMatrix leaves it, in one forward and one backward
// sweep: what forward dynamics needs
void treeBiasAndMassMatrix(const Robot& robot, Workspace& ws, const VectorIn& qd,
                           VectorOut bias) noexcept;

// qdd = (M(q) + diag(extra))^-1 (tau - C(q, qd) qd - g(q)): the kinematics,
// the bias and M in one sweep, then the solve; extra (nullptr for none) is a
// diagonal added to M, as the elastic plant's trapezoidal rule needs
void treeForwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                         const VectorIn& tau, VectorOut qdd,
                         const Eigen::VectorXd* extra = nullptr) noexcept;

// ws.H = L^T D L in place (Featherstone's LTDL; ws.d_inv = D^-1), then
// b = H^-1 b
void treeSolve(const Robot& robot, Workspace& ws, VectorOut b) noexcept;

}  // namespace gtc::detail
