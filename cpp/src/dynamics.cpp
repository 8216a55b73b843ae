// Dynamics terms on Pinocchio, and the one-pass passivity inverse dynamics.
#include "gtc/dynamics.hpp"

#include "gtc/errors.hpp"

#include "tree_dynamics.hpp"

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace gtc {
namespace {

// without branches: x * 0 is 0 for every finite x and NaN otherwise
bool allFinite(const VectorIn& x) noexcept { return (x.array() * 0.0).sum() == 0.0; }

bool sizesOk(const Robot& robot, const Workspace& ws) noexcept {
  return ws.zero.size() == robot.nv();
}

// the guard of the (q, qd, x) -> out calls: sizes first (out untouched), then
// finiteness (out zeroed)
Status checkArguments(const Robot& robot, const Workspace& ws, const VectorIn& q,
                      const VectorIn& qd, const VectorIn& x, VectorOut out) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || qd.size() != n || x.size() != n || out.size() != n)
    return Status::kInvalidSize;
  if (!allFinite(q) || !allFinite(qd) || !allFinite(x)) {
    out.setZero();
    return Status::kNonFinite;
  }
  return Status::kOk;
}

// finite inputs can still overflow (e.g. q = 1e308): every result is checked
template <typename Derived>
Status resultStatus(const Eigen::MatrixBase<Derived>& out) noexcept {
  return (out.array() * 0.0).sum() == 0.0 ? Status::kOk : Status::kNonFiniteResult;
}

}  // namespace

Workspace::Workspace(const Robot& robot)
    : data(robot.model()),
      bodies(robot.tree().size()),
      H(Eigen::MatrixXd::Zero(robot.nv(), robot.nv())),
      d_inv(Eigen::VectorXd::Zero(robot.nv())),
      bias(Eigen::VectorXd::Zero(robot.nv())),
      J(6, robot.nv()),
      zero(Eigen::VectorXd::Zero(robot.nv())) {
  J.setZero();
  // pinocchio::Data holds four (nv, nv, nv) tensors of second-order
  // derivatives and the (6, nv, nv) kinematic Hessians, 32 nv^3 bytes (256 MB
  // at nv = 200, 32 GB at 1000): gtc never uses them, so every workspace
  // frees them and costs O(nv^2)
  data.d2tau_dqdq.resize(0, 0, 0);
  data.d2tau_dvdv.resize(0, 0, 0);
  data.d2tau_dqdv.resize(0, 0, 0);
  data.d2tau_dadq.resize(0, 0, 0);
  data.kinematic_hessians.resize(0, 0, 0);
}

Status massMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, MatrixOut M) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || M.rows() != n || M.cols() != n)
    return Status::kInvalidSize;
  if (!allFinite(q)) {
    M.setZero();
    return Status::kNonFinite;
  }
  // the CRBA of tree_dynamics.cpp fills the diagonal and, of the upper
  // triangle, the entries of ancestor pairs; the others are zero for a tree
  // (whatever an earlier call left there, e.g. for another robot)
  ws.H.triangularView<Eigen::StrictlyUpper>().setZero();
  detail::treeKinematics(robot, ws, q);
  detail::treeMassMatrix(robot, ws);
  M = ws.H.selfadjointView<Eigen::Upper>();
  return resultStatus(M);
}

Status coriolisMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                      MatrixOut C) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || qd.size() != n || C.rows() != n || C.cols() != n)
    return Status::kInvalidSize;
  if (!allFinite(q) || !allFinite(qd)) {
    C.setZero();
    return Status::kNonFinite;
  }
  C = pinocchio::computeCoriolisMatrix(robot.model(), ws.data, q, qd);
  return resultStatus(C);
}

Status gravity(const Robot& robot, Workspace& ws, const VectorIn& q, VectorOut g) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || g.size() != n) return Status::kInvalidSize;
  if (!allFinite(q)) {
    g.setZero();
    return Status::kNonFinite;
  }
  g = pinocchio::computeGeneralizedGravity(robot.model(), ws.data, q);
  return resultStatus(g);
}

Status inverseDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& qdd, VectorOut tau) noexcept {
  if (const Status st = checkArguments(robot, ws, q, qd, qdd, tau); st != Status::kOk)
    return st;
  tau = pinocchio::rnea(robot.model(), ws.data, q, qd, qdd);
  return resultStatus(tau);
}

Status forwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& tau, VectorOut qdd) noexcept {
  if (const Status st = checkArguments(robot, ws, q, qd, tau, qdd); st != Status::kOk)
    return st;
  qdd = pinocchio::aba(robot.model(), ws.data, q, qd, tau);
  return resultStatus(qdd);
}

Status forwardDynamicsCholesky(const Robot& robot, Workspace& ws, const VectorIn& q,
                               const VectorIn& qd, const VectorIn& tau, VectorOut qdd) noexcept {
  if (const Status st = checkArguments(robot, ws, q, qd, tau, qdd); st != Status::kOk)
    return st;
  detail::treeForwardDynamics(robot, ws, q, qd, tau, qdd);
  return resultStatus(qdd);
}

// the passivity pass (tree_dynamics.cpp): Niemeyer and Slotine's Newton-Euler
// form with the body Coriolis matrix of Echeandia and Wensing (2021),
//   B(v) vr = 1/2 [ v x* (I vr) + vr x* (I v) - I (v x vr) ],
// which makes sum_i J_i^T (I_i J_i_dot + B_i J_i) the Christoffel C(q, qd).
// For vr = v it reduces to RNEA's v x* (I v). The force is evaluated at the
// centre of mass, where I = diag(m 1, I_c) and B(v) vr works out to
// (m wr x nu_c, 1/2 [w x I_c wr + wr x I_c w - I_c (w x wr)]), with nu_c the
// linear velocity of the CoM and w, wr the angular velocities: about half the
// work of three spatial inertia products.
Status passivityTorque(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                       const VectorIn& qd_ref, const VectorIn& qdd_ref, VectorOut tau) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || qd.size() != n || qd_ref.size() != n ||
      qdd_ref.size() != n || tau.size() != n)
    return Status::kInvalidSize;
  if (!allFinite(q) || !allFinite(qd) || !allFinite(qd_ref) || !allFinite(qdd_ref)) {
    tau.setZero();
    return Status::kNonFinite;
  }
  detail::treeKinematics(robot, ws, q);
  detail::treePassivity(robot, ws, qd, qd_ref, qdd_ref, tau);
  // reflected rotor inertia: a constant diagonal of M, so no Coriolis part
  tau += robot.model().armature.cwiseProduct(qdd_ref);
  return resultStatus(tau);
}

Status frameJacobian(const Robot& robot, Workspace& ws, const VectorIn& q,
                     pinocchio::FrameIndex frame, ReferenceFrame reference, MatrixOut J) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || J.rows() != 6 || J.cols() != n)
    return Status::kInvalidSize;
  if (frame >= robot.model().frames.size()) return Status::kInvalidFrame;
  if (!allFinite(q)) {
    J.setZero();
    return Status::kNonFinite;
  }
  ws.J.setZero();
  pinocchio::computeFrameJacobian(robot.model(), ws.data, q, frame, reference, ws.J);
  J = ws.J;
  return resultStatus(J);
}

Status framePosition(const Robot& robot, Workspace& ws, const VectorIn& q,
                     pinocchio::FrameIndex frame, Eigen::Ref<Eigen::Vector3d> p) noexcept {
  if (!sizesOk(robot, ws) || q.size() != robot.nv()) return Status::kInvalidSize;
  if (frame >= robot.model().frames.size()) return Status::kInvalidFrame;
  if (!allFinite(q)) {
    p.setZero();
    return Status::kNonFinite;
  }
  pinocchio::forwardKinematics(robot.model(), ws.data, q);
  p = pinocchio::updateFramePlacement(robot.model(), ws.data, frame).translation();
  return resultStatus(p);
}

Status frameJdotQd(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                   pinocchio::FrameIndex frame, ReferenceFrame reference,
                   Vector6Out jdot_qd) noexcept {
  const int n = robot.nv();
  if (!sizesOk(robot, ws) || q.size() != n || qd.size() != n) return Status::kInvalidSize;
  if (frame >= robot.model().frames.size()) return Status::kInvalidFrame;
  if (!allFinite(q) || !allFinite(qd)) {
    jdot_qd.setZero();
    return Status::kNonFinite;
  }
  // the frame's acceleration at qdd = 0 is J_dot qd
  pinocchio::forwardKinematics(robot.model(), ws.data, q, qd, ws.zero);
  if (reference == pinocchio::LOCAL_WORLD_ALIGNED) {
    jdot_qd = pinocchio::getFrameClassicalAcceleration(robot.model(), ws.data, frame, reference)
                  .toVector();
  } else {
    jdot_qd = pinocchio::getFrameAcceleration(robot.model(), ws.data, frame, reference).toVector();
  }
  return resultStatus(jdot_qd);
}

// the throwing side
namespace checked {
namespace {

using Inputs = std::initializer_list<std::pair<const char*, const VectorIn*>>;

// sizes and finiteness are checked before the call; what is left is an
// overflow (a non-finite result) or a workspace built for another robot
template <typename Out>
void throwIf(Status s, const char* call, const char* out_name, const Out& out, Inputs inputs) {
  if (s == Status::kOk) return;
  if (s == Status::kNonFiniteResult)
    throw NonFiniteResult(check::nonFiniteResultMessage(call, out_name, out, inputs));
  throw std::invalid_argument(std::string(call) + ": " + toString(s) +
                              " (is the workspace built for this robot?)");
}

void frameIndex(const Robot& robot, pinocchio::FrameIndex frame) {
  const auto nframes = robot.model().frames.size();
  if (frame >= nframes) {
    throw std::invalid_argument("frame: expected an index below " + std::to_string(nframes) +
                                ", got " + std::to_string(frame));
  }
}

void matrix(const char* name, Eigen::Index rows, Eigen::Index cols, Eigen::Index er,
            Eigen::Index ec) {
  if (rows != er || cols != ec) {
    throw std::invalid_argument(std::string(name) + ": expected shape (" + std::to_string(er) +
                                ", " + std::to_string(ec) + "), got (" + std::to_string(rows) +
                                ", " + std::to_string(cols) + ")");
  }
}

}  // namespace

void massMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, MatrixOut M) {
  check::vector("q", q, robot.nv());
  matrix("M", M.rows(), M.cols(), robot.nv(), robot.nv());
  throwIf(gtc::massMatrix(robot, ws, q, M), "mass_matrix", "M", M, {{"q", &q}});
}

void coriolisMatrix(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                    MatrixOut C) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  matrix("C", C.rows(), C.cols(), robot.nv(), robot.nv());
  throwIf(gtc::coriolisMatrix(robot, ws, q, qd, C), "coriolis_matrix", "C", C, {{"q", &q}, {"qd", &qd}});
}

void gravity(const Robot& robot, Workspace& ws, const VectorIn& q, VectorOut g) {
  check::vector("q", q, robot.nv());
  check::size("g", g.size(), robot.nv());
  throwIf(gtc::gravity(robot, ws, q, g), "gravity", "g", g, {{"q", &q}});
}

void inverseDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& qdd, VectorOut tau) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  check::vector("qdd", qdd, robot.nv());
  check::size("tau", tau.size(), robot.nv());
  throwIf(gtc::inverseDynamics(robot, ws, q, qd, qdd, tau), "inverse_dynamics", "tau", tau,
          {{"q", &q}, {"qd", &qd}, {"qdd", &qdd}});
}

void passivityTorque(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& qd_ref, const VectorIn& qdd_ref, VectorOut tau) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  check::vector("qd_ref", qd_ref, robot.nv());
  check::vector("qdd_ref", qdd_ref, robot.nv());
  check::size("tau", tau.size(), robot.nv());
  throwIf(gtc::passivityTorque(robot, ws, q, qd, qd_ref, qdd_ref, tau), "passivity_torque", "tau", tau,
          {{"q", &q}, {"qd", &qd}, {"qd_ref", &qd_ref}, {"qdd_ref", &qdd_ref}});
}

void forwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                     const VectorIn& tau, VectorOut qdd) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  check::vector("tau", tau, robot.nv());
  check::size("qdd", qdd.size(), robot.nv());
  throwIf(gtc::forwardDynamics(robot, ws, q, qd, tau, qdd), "forward_dynamics", "qdd", qdd,
          {{"q", &q}, {"qd", &qd}, {"tau", &tau}});
}

void frameJacobian(const Robot& robot, Workspace& ws, const VectorIn& q,
                   pinocchio::FrameIndex frame, ReferenceFrame reference, MatrixOut J) {
  check::vector("q", q, robot.nv());
  frameIndex(robot, frame);
  matrix("J", J.rows(), J.cols(), 6, robot.nv());
  throwIf(gtc::frameJacobian(robot, ws, q, frame, reference, J), "frame_jacobian", "J", J, {{"q", &q}});
}

void framePosition(const Robot& robot, Workspace& ws, const VectorIn& q,
                   pinocchio::FrameIndex frame, Eigen::Ref<Eigen::Vector3d> p) {
  check::vector("q", q, robot.nv());
  frameIndex(robot, frame);
  throwIf(gtc::framePosition(robot, ws, q, frame, p), "frame_position", "p", p, {{"q", &q}});
}

void frameJdotQd(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                 pinocchio::FrameIndex frame, ReferenceFrame reference, Vector6Out jdot_qd) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  frameIndex(robot, frame);
  throwIf(gtc::frameJdotQd(robot, ws, q, qd, frame, reference, jdot_qd), "frame_jdot_qd", "jdot_qd", jdot_qd,
          {{"q", &q}, {"qd", &qd}});
}

}  // namespace checked
}  // namespace gtc
