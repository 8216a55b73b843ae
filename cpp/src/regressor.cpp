// The passivity regressor Y(q, qd, qd_ref, qdd_ref) in one recursive pass.
#include "gtc/regressor.hpp"

#include "gtc/errors.hpp"

#include "tree_dynamics.hpp"

#include <pinocchio/multibody/visitor.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>
#include <string>

namespace gtc {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Matrix3x6 = Eigen::Matrix<double, 3, 6>;

Matrix3d skew(const Vector3d& x) noexcept {
  Matrix3d S;
  S << 0.0, -x[2], x[1], x[2], 0.0, -x[0], -x[1], x[0], 0.0;
  return S;
}

// L(x) p_I = I x for the rotational parameters p_I = (I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)
Matrix3x6 inertiaProductMap(const Vector3d& x) noexcept {
  Matrix3x6 L;
  L << x[0], x[1], 0.0, x[2], 0.0, 0.0,
       0.0, x[0], x[1], 0.0, x[2], 0.0,
       0.0, 0.0, 0.0, x[0], x[1], x[2];
  return L;
}

// A(v, vr, ar) with A pi = I ar + B(v) vr, the body force of the passivity pass,
// I = [[m 1, -h x], [h x, I_o]] about the body origin and Echeandia and Wensing's
//   B(v) vr = 1/2 [ v x* (I vr) + vr x* (I v) - I (v x vr) ].
// Written out, with v = (nu, w), vr = (., wr), ar = (al, aw) [linear; angular],
// alpha = al + wr x nu and beta = aw - 1/2 w x wr:
//   linear  = m alpha + aw x h + wr x (w x h)
//   angular = h x alpha + I_o beta + 1/2 (w x I_o wr + wr x I_o w)
// For vr = v this is RNEA's I a + v x* (I v).
Matrix6x10 bodyMatrix(const pinocchio::Motion& v, const pinocchio::Motion& vr,
                      const pinocchio::Motion& ar) noexcept {
  const Vector3d nu = v.linear(), w = v.angular(), wr = vr.angular();
  const Vector3d aw = ar.angular();
  const Vector3d alpha = ar.linear() + wr.cross(nu);
  const Vector3d beta = aw - 0.5 * w.cross(wr);
  const Matrix3d Sw = skew(w), Swr = skew(wr);
  Matrix6x10 A;
  A.setZero();
  A.block<3, 1>(0, 0) = alpha;
  A.block<3, 3>(0, 1) = skew(aw) + Swr * Sw;
  A.block<3, 3>(3, 1) = -skew(alpha);
  A.block<3, 6>(3, 4) =
      inertiaProductMap(beta) + 0.5 * (Sw * inertiaProductMap(wr) + Swr * inertiaProductMap(w));
  return A;
}

// forward pass of passivityRegressor: placements, the velocities v, vr, the
// reference acceleration ar (gravity as an upward base acceleration, d/dt(J)
// qd_ref included) as in gtc::passivityTorque, then A per body and the joint
// axes in the world frame
struct RegressorForwardStep : pinocchio::fusion::JointUnaryVisitorBase<RegressorForwardStep> {
  using ArgsType =
      boost::fusion::vector<const pinocchio::Model&, RegressorWorkspace&, const VectorIn&,
                            const VectorIn&, const VectorIn&, const VectorIn&, const VectorIn&>;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel,
                   pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pinocchio::Model& model, RegressorWorkspace& ws, const VectorIn& q,
                   const VectorIn& qd, const VectorIn& qd_ref, const VectorIn& qdd_ref,
                   const VectorIn& ones) {
    pinocchio::Data& data = ws.data;
    const pinocchio::JointIndex i = jmodel.id();
    const pinocchio::JointIndex parent = model.parents[i];
    jmodel.calc(jdata.derived(), q);

    // placements and the joint axis S (body frame; 1-DoF joints)
    data.liMi[i] = model.jointPlacements[i] * jdata.M();
    data.oMi[i] = parent > 0 ? data.oMi[parent] * data.liMi[i] : data.liMi[i];
    const pinocchio::Motion S = jdata.S() * jmodel.jointVelocitySelector(ones);
    const pinocchio::Motion vj_ref = jdata.S() * jmodel.jointVelocitySelector(qd_ref);

    // velocities, reference acceleration
    data.v[i] = jdata.S() * jmodel.jointVelocitySelector(qd);
    ws.vr[i] = vj_ref;
    if (parent > 0) {
      data.v[i] += data.liMi[i].actInv(data.v[parent]);
      ws.vr[i] += data.liMi[i].actInv(ws.vr[parent]);
    }
    ws.ar[i] = data.liMi[i].actInv(ws.ar[parent]);
    ws.ar[i] += jdata.S() * jmodel.jointVelocitySelector(qdd_ref);
    ws.ar[i] += data.v[i].cross(vj_ref);

    ws.A[i - 1] = bodyMatrix(data.v[i], ws.vr[i], ws.ar[i]);
    ws.S_world.col(jmodel.idx_v()) = data.oMi[i].act(S).toVector();
  }
};

void forwardPass(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q, const VectorIn& qd,
                 const VectorIn& qd_ref, const VectorIn& qdd_ref) noexcept {
  const pinocchio::Model& model = robot.model();
  ws.data.v[0].setZero();
  ws.vr[0].setZero();
  ws.ar[0] = -model.gravity;
  using Forward = RegressorForwardStep;
  const VectorIn ones(ws.ones);  // held here: the args keep references
  Forward::ArgsType args(model, ws, q, qd, qd_ref, qdd_ref, ones);
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
    Forward::run(model.joints[i], ws.data.joints[i], args);
}

// Y theta (the body columns) and the body blocks of Y^T s on gtc's recursive
// passes, after detail::treeKinematics. Forward, body k in its tree frame (joint
// axis z): v, w, wr and the reference acceleration (a, alpha) as in the passivity
// pass of tree_dynamics.cpp, and u = J_k s = (u_l, u_a), the velocity s gives it,
//   u_a = R^T u_a,parent + z s_k,   u_l = R^T (u_l,parent + u_a,parent x p)  [+ z s_k, prismatic].
// Then, in Pinocchio's body frame (theta's pi = (m, h, I_o) are there; P_k maps
// the tree frame to it), with al = a + wr x v (bodyMatrix's alpha) and aw = alpha:
//   F = m al + aw x h + wr x (w x h)
//   N = h x al + I_o aw + w x (I_o wr) - tr(I_o) / 2 (w x wr)
// bodyMatrix's force, its 1/2 (w x I_o wr + wr x I_o w) - 1/2 I_o (w x wr) written
// with (I x) x y + x x (I y) = (tr(I) 1 - I)(x x y) for a symmetric I; and the
// block y_k of Y^T s, y_k^T pi = u_l . F + u_a . N for every pi:
//   y_m = u_l . al
//   y_h = u_l x aw + (u_l x wr) x w + al x u_a                     (a . (b x c) = (a x b) . c)
//   y_I: u_a^T I_o aw + (u_a x w)^T I_o wr - tr(I_o) d = <I_o, sym(M)>,
//        M = u_a aw^T + (u_a x w) wr^T - d 1,  d = u_a . (w x wr) / 2,
//        in pi's order (I_xx, I_xy, I_yy, I_xz, I_yz, I_zz): (M00, M01 + M10, M11, M02 + M20, M12 + M21, M22).
// Backward as in the passivity pass: tau_k = z . N (revolute) or z . F
// (prismatic), and the parent takes (R F, R N + p x R F).
void treeProducts(const Robot& robot, RegressorWorkspace& ws, const VectorIn& qd,
                  const VectorIn& qd_ref, const VectorIn& qdd_ref, const VectorIn& theta,
                  const VectorIn& s, VectorOut tau, VectorOut Yt_s) noexcept {
  const std::vector<detail::TreeJoint>& tree = robot.tree();
  std::vector<detail::TreeBody>& bodies = ws.tree.bodies;
  const Vector3d g = robot.model().gravity.linear();
  const int n = static_cast<int>(tree.size());
  for (int k = 0; k < n; ++k) {
    const detail::TreeJoint& j = tree[k];
    detail::TreeBody& b = bodies[k];
    Vector3d& ul = ws.s_linear[k];
    Vector3d& ua = ws.s_angular[k];
    if (j.parent < 0) {
      b.w.setZero();
      b.v.setZero();
      b.wr.setZero();
      b.alpha.setZero();
      b.a.noalias() = -(b.R.transpose() * g);
      ul.setZero();
      ua.setZero();
    } else {
      const detail::TreeBody& P = bodies[j.parent];
      const Vector3d& ul_p = ws.s_linear[j.parent];
      const Vector3d& ua_p = ws.s_angular[j.parent];
      b.w.noalias() = b.R.transpose() * P.w;
      b.v.noalias() = b.R.transpose() * (P.v + P.w.cross(b.p));
      b.wr.noalias() = b.R.transpose() * P.wr;
      b.alpha.noalias() = b.R.transpose() * P.alpha;
      b.a.noalias() = b.R.transpose() * (P.a + P.alpha.cross(b.p));
      ua.noalias() = b.R.transpose() * ua_p;
      ul.noalias() = b.R.transpose() * (ul_p + ua_p.cross(b.p));
    }
    // the joint's own terms; x x z = (x_y, -x_x, 0)
    const double qdr = qd_ref[k];
    if (j.revolute) {
      b.w.z() += qd[k];
      b.wr.z() += qdr;
      b.alpha.z() += qdd_ref[k];
      b.alpha += qdr * Vector3d(b.w.y(), -b.w.x(), 0.0);
      b.a += qdr * Vector3d(b.v.y(), -b.v.x(), 0.0);
      ua.z() += s[k];
    } else {
      b.v.z() += qd[k];
      b.a.z() += qdd_ref[k];
      b.a += qdr * Vector3d(b.w.y(), -b.w.x(), 0.0);
      ul.z() += s[k];
    }

    // the motions in Pinocchio's body frame
    Vector3d al = b.a + b.wr.cross(b.v), aw = b.alpha, w = b.w, wr = b.wr, xl = ul, xa = ua;
    if (ws.rotated[k]) {
      const Matrix3d& Pk = ws.frame[k];
      al = Pk * al;
      aw = Pk * aw;
      w = Pk * w;
      wr = Pk * wr;
      xl = Pk * xl;
      xa = Pk * xa;
    }
    // the force of pi, and y_k
    const auto pi = theta.segment<10>(10 * k);
    const double m = pi[0];
    const Vector3d h = pi.segment<3>(1);
    Matrix3d Io;
    Io << pi[4], pi[5], pi[7], pi[5], pi[6], pi[8], pi[7], pi[8], pi[9];
    const Vector3d w_wr = w.cross(wr);
    Vector3d F = m * al + aw.cross(h) + wr.cross(w.cross(h));
    Vector3d N = h.cross(al) + Io * aw + w.cross(Io * wr) - (0.5 * Io.trace()) * w_wr;
    auto y = Yt_s.segment<10>(10 * k);
    y[0] = xl.dot(al);
    y.segment<3>(1) = xl.cross(aw) + xl.cross(wr).cross(w) + al.cross(xa);
    const Vector3d xw = xa.cross(w);
    const double d = 0.5 * xa.dot(w_wr);
    y[4] = xa.x() * aw.x() + xw.x() * wr.x() - d;
    y[5] = xa.x() * aw.y() + xa.y() * aw.x() + xw.x() * wr.y() + xw.y() * wr.x();
    y[6] = xa.y() * aw.y() + xw.y() * wr.y() - d;
    y[7] = xa.x() * aw.z() + xa.z() * aw.x() + xw.x() * wr.z() + xw.z() * wr.x();
    y[8] = xa.y() * aw.z() + xa.z() * aw.y() + xw.y() * wr.z() + xw.z() * wr.y();
    y[9] = xa.z() * aw.z() + xw.z() * wr.z() - d;
    if (ws.rotated[k]) {
      const Matrix3d& Pk = ws.frame[k];
      b.F.noalias() = Pk.transpose() * F;
      b.N.noalias() = Pk.transpose() * N;
    } else {
      b.F = F;
      b.N = N;
    }
  }
  for (int k = n - 1; k >= 0; --k) {
    const detail::TreeJoint& j = tree[k];
    const detail::TreeBody& b = bodies[k];
    tau[k] = j.revolute ? b.N.z() : b.F.z();
    if (j.parent >= 0) {
      detail::TreeBody& P = bodies[j.parent];
      const Vector3d F = b.R * b.F;
      P.F += F;
      P.N += b.R * b.N + b.p.cross(F);
    }
  }
}

bool columnsOk(const RegressorColumns& c) noexcept {
  return !c.friction || (c.coulomb_velocity > 0.0 && std::isfinite(c.coulomb_velocity));
}

}  // namespace

int RegressorColumns::count(const Robot& robot) const noexcept {
  return 10 * numBodies(robot) + (armature ? robot.nv() : 0) + (friction ? 2 * robot.nv() : 0);
}

Eigen::VectorXd inertialParameters(const Robot& robot, const RegressorColumns& columns) {
  const pinocchio::Model& model = robot.model();
  const int N = numBodies(robot), n = robot.nv();
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(columns.count(robot));
  for (int b = 0; b < N; ++b) theta.segment<10>(10 * b) = model.inertias[b + 1].toDynamicParameters();
  if (columns.armature) theta.segment(10 * N, n) = model.armature;
  return theta;
}

Eigen::Matrix4d pseudoInertia(const Eigen::Ref<const Eigen::Matrix<double, 10, 1>>& pi) noexcept {
  Matrix3d I;
  I << pi[4], pi[5], pi[7], pi[5], pi[6], pi[8], pi[7], pi[8], pi[9];
  Eigen::Matrix4d P;
  P.topLeftCorner<3, 3>() = 0.5 * I.trace() * Matrix3d::Identity() - I;
  P.topRightCorner<3, 1>() = pi.segment<3>(1);
  P.bottomLeftCorner<1, 3>() = pi.segment<3>(1).transpose();
  P(3, 3) = pi[0];
  return P;
}

Eigen::Matrix<double, 10, 1> parametersOfPseudoInertia(const Eigen::Matrix4d& P) noexcept {
  const Matrix3d Sigma = P.topLeftCorner<3, 3>();
  const Matrix3d I = Sigma.trace() * Matrix3d::Identity() - Sigma;
  Eigen::Matrix<double, 10, 1> pi;
  pi << P(3, 3), P(0, 3), P(1, 3), P(2, 3), I(0, 0), I(0, 1), I(1, 1), I(0, 2), I(1, 2), I(2, 2);
  return pi;
}

Eigen::VectorXd nearestPhysical(const Eigen::VectorXd& pi, double min_eigenvalue, double max_radius) {
  if (pi.size() % 10 != 0 || pi.size() == 0)
    throw std::invalid_argument("pi: expected 10 parameters per body, got " + std::to_string(pi.size()));
  if (!(min_eigenvalue > 0.0) || !std::isfinite(min_eigenvalue))
    throw std::invalid_argument("min_eigenvalue: expected a finite value > 0 [kg m^2], got " +
                                check::repr(min_eigenvalue));
  if (!(max_radius > 0.0) || !std::isfinite(max_radius))
    throw std::invalid_argument("max_radius: expected a finite value > 0 [m], got " + check::repr(max_radius));
  Eigen::VectorXd out = pi;
  for (Eigen::Index b = 0; b < pi.size() / 10; ++b) {
    const Eigen::Matrix<double, 10, 1> p = pi.segment<10>(10 * b);
    if (!p.allFinite() || !(p[0] > 0.0))
      throw std::invalid_argument("pi[" + std::to_string(10 * b) + "]: body " + std::to_string(b) +
                                  " needs a finite mass > 0 [kg] (and finite parameters), got " +
                                  std::to_string(p[0]));
    const Eigen::Matrix4d P = pseudoInertia(p);
    const Vector3d h = P.topRightCorner<3, 1>();
    const Matrix3d Sigma_c = P.topLeftCorner<3, 3>() - h * h.transpose() / p[0];
    const Eigen::SelfAdjointEigenSolver<Matrix3d> eig(Sigma_c);
    if (eig.eigenvalues()[0] >= min_eigenvalue) continue;
    const double radius = std::sqrt(min_eigenvalue / p[0]);
    if (radius > max_radius)
      throw std::invalid_argument(
          "min_eigenvalue: " + check::repr(min_eigenvalue) + " kg m^2 would spread body " + std::to_string(b) +
          " (m = " + check::repr(p[0]) + " kg) at least sqrt(min_eigenvalue / m) = " + check::repr(radius) +
          " m from its centre of mass along every axis, more than max_radius = " + check::repr(max_radius) +
          " m: the floor is a small correction of the directions that are not physical (e.g. 1e-5 to 1e-4 kg m^2)");
    const Vector3d raised = eig.eigenvalues().cwiseMax(min_eigenvalue);
    Eigen::Matrix4d Q = P;
    Q.topLeftCorner<3, 3>() =
        eig.eigenvectors() * raised.asDiagonal() * eig.eigenvectors().transpose() + h * h.transpose() / p[0];
    out.segment<10>(10 * b) = parametersOfPseudoInertia(Q);
  }
  return out;
}

RegressorWorkspace::RegressorWorkspace(const Robot& robot)
    : data(robot.model()),
      vr(robot.model().njoints, pinocchio::Motion::Zero()),
      ar(robot.model().njoints, pinocchio::Motion::Zero()),
      A(numBodies(robot), Matrix6x10::Zero()),
      S_world(Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, robot.nv())),
      ones(Eigen::VectorXd::Ones(robot.nv())),
      tree(robot),
      s_linear(robot.tree().size(), Vector3d::Zero()),
      s_angular(robot.tree().size(), Vector3d::Zero()),
      frame(robot.tree().size(), Matrix3d::Identity()),
      rotated(robot.tree().size(), 0) {
  // the tree frame of body k is Pinocchio's rotated by a constant P_k (P_k z = the
  // joint axis; gtc::detail::TreeJoint), with E_k = P_parent^T R_placement P_k, so
  // that P_k = R_placement^T P_parent E_k from the root (P of the base: 1)
  const pinocchio::Model& model = robot.model();
  const std::vector<detail::TreeJoint>& joints = robot.tree();
  for (std::size_t k = 0; k < joints.size(); ++k) {
    const int up = joints[k].parent;
    const Matrix3d& R = model.jointPlacements[k + 1].rotation();
    frame[k] = R.transpose() * (up >= 0 ? frame[up] : Matrix3d::Identity()) * joints[k].E;
    // z-axis joints (most arms'): P_k = 1 to rounding, taken exactly
    if ((frame[k] - Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-14)
      frame[k].setIdentity();
    else
      rotated[k] = 1;
  }
}

Status passivityRegressor(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                          const VectorIn& qd, const VectorIn& qd_ref, const VectorIn& qdd_ref,
                          MatrixOut Y, const RegressorColumns& columns) noexcept {
  const pinocchio::Model& model = robot.model();
  const int n = robot.nv(), N = numBodies(robot);
  if (ws.ones.size() != n || q.size() != n || qd.size() != n || qd_ref.size() != n ||
      qdd_ref.size() != n || Y.rows() != n || Y.cols() != columns.count(robot))
    return Status::kInvalidSize;
  if (!columnsOk(columns)) return Status::kInvalidGains;
  Y.setZero();
  if (!q.allFinite() || !qd.allFinite() || !qd_ref.allFinite() || !qdd_ref.allFinite())
    return Status::kNonFinite;
  forwardPass(robot, ws, q, qd, qd_ref, qdd_ref);

  // block b, row j (j supports b): (S_j in the frame of body b)^T A_b
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i) {
    const pinocchio::SE3& oMb = ws.data.oMi[i];
    const Eigen::Index col = 10 * Eigen::Index(i - 1);
    for (pinocchio::JointIndex j = i; j > 0; j = model.parents[j]) {
      const int row = model.joints[j].idx_v();
      const pinocchio::Motion s = oMb.actInv(pinocchio::Motion(ws.S_world.col(row)));
      Y.block<1, 10>(row, col).noalias() = s.toVector().transpose() * ws.A[i - 1];
    }
  }

  // extra columns: armature, then viscous and Coulomb friction at the reference velocity
  Eigen::Index col = 10 * N;
  if (columns.armature) {
    for (int j = 0; j < n; ++j) Y(j, col + j) = qdd_ref[j];
    col += n;
  }
  if (columns.friction) {
    for (int j = 0; j < n; ++j) {
      Y(j, col + j) = qd_ref[j];
      Y(j, col + n + j) = std::tanh(qd_ref[j] / columns.coulomb_velocity);
    }
  }
  return Status::kOk;
}

Status passivityRegressorProducts(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                                  const VectorIn& qd, const VectorIn& qd_ref,
                                  const VectorIn& qdd_ref, const VectorIn& theta,
                                  const VectorIn& s, VectorOut tau, VectorOut Yt_s,
                                  const RegressorColumns& columns) noexcept {
  const int n = robot.nv(), N = numBodies(robot), p = columns.count(robot);
  if (ws.ones.size() != n || q.size() != n || qd.size() != n || qd_ref.size() != n ||
      qdd_ref.size() != n || s.size() != n || theta.size() != p || tau.size() != n ||
      Yt_s.size() != p)
    return Status::kInvalidSize;
  if (!columnsOk(columns)) return Status::kInvalidGains;
  if (!q.allFinite() || !qd.allFinite() || !qd_ref.allFinite() || !qdd_ref.allFinite() ||
      !theta.allFinite() || !s.allFinite()) {
    tau.setZero();
    Yt_s.setZero();
    return Status::kNonFinite;
  }
  detail::treeKinematics(robot, ws.tree, q);
  treeProducts(robot, ws, qd, qd_ref, qdd_ref, theta, s, tau, Yt_s);

  // extra columns
  int col = 10 * N;
  if (columns.armature) {
    tau += theta.segment(col, n).cwiseProduct(qdd_ref);
    Yt_s.segment(col, n) = qdd_ref.cwiseProduct(s);
    col += n;
  }
  if (columns.friction) {
    for (int j = 0; j < n; ++j) {
      const double c = std::tanh(qd_ref[j] / columns.coulomb_velocity);
      tau[j] += theta[col + j] * qd_ref[j] + theta[col + n + j] * c;
      Yt_s[col + j] = qd_ref[j] * s[j];
      Yt_s[col + n + j] = c * s[j];
    }
  }
  return Status::kOk;
}

namespace checked {
namespace {

void columnsValid(const RegressorColumns& c) {
  if (!columnsOk(c))
    throw std::invalid_argument("coulomb_velocity: expected a finite value > 0 [rad/s], got " +
                                std::to_string(c.coulomb_velocity));
}

void throwIf(Status s, const char* call) {
  if (s == Status::kOk) return;
  throw std::invalid_argument(std::string(call) + ": " + toString(s) +
                              " (is the workspace built for this robot?)");
}

}  // namespace

void passivityRegressor(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                        const VectorIn& qd, const VectorIn& qd_ref, const VectorIn& qdd_ref,
                        MatrixOut Y, const RegressorColumns& columns) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  check::vector("qd_ref", qd_ref, robot.nv());
  check::vector("qdd_ref", qdd_ref, robot.nv());
  columnsValid(columns);
  if (Y.rows() != robot.nv() || Y.cols() != columns.count(robot))
    throw std::invalid_argument("Y: expected shape (" + std::to_string(robot.nv()) + ", " +
                                std::to_string(columns.count(robot)) + "), got (" +
                                std::to_string(Y.rows()) + ", " + std::to_string(Y.cols()) + ")");
  throwIf(gtc::passivityRegressor(robot, ws, q, qd, qd_ref, qdd_ref, Y, columns),
          "passivity_regressor");
}

void passivityRegressorProducts(const Robot& robot, RegressorWorkspace& ws, const VectorIn& q,
                                const VectorIn& qd, const VectorIn& qd_ref,
                                const VectorIn& qdd_ref, const VectorIn& theta, const VectorIn& s,
                                VectorOut tau, VectorOut Yt_s, const RegressorColumns& columns) {
  check::vector("q", q, robot.nv());
  check::vector("qd", qd, robot.nv());
  check::vector("qd_ref", qd_ref, robot.nv());
  check::vector("qdd_ref", qdd_ref, robot.nv());
  check::vector("s", s, robot.nv());
  columnsValid(columns);
  check::vector("theta", theta, columns.count(robot));
  check::size("tau", tau.size(), robot.nv());
  check::size("Yt_s", Yt_s.size(), columns.count(robot));
  throwIf(gtc::passivityRegressorProducts(robot, ws, q, qd, qd_ref, qdd_ref, theta, s, tau, Yt_s,
                                          columns),
          "passivity_regressor_products");
}

}  // namespace checked
}  // namespace gtc
