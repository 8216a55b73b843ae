// Recursive dynamics passes over gtc's trees of 1-DoF joints (see
// tree_dynamics.hpp). Notation: body k's frame has its joint axis along z;
// (R, p) maps body coordinates to the parent's, x_parent = R x + p. A motion
// is (linear v at the body origin, angular w), a force (linear F, moment N
// about the body origin).
#include "tree_dynamics.hpp"

#include <cmath>

namespace gtc::detail {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// z x u and u x z, the cross products with the joint axis
Vector3d zCross(const Vector3d& u) { return {-u.y(), u.x(), 0.0}; }
Vector3d crossZ(const Vector3d& u) { return {u.y(), -u.x(), 0.0}; }

}  // namespace

void treeKinematics(const Robot& robot, Workspace& ws, const VectorIn& q) noexcept {
  const std::vector<TreeJoint>& tree = robot.tree();
  for (std::size_t k = 0; k < tree.size(); ++k) {
    const TreeJoint& j = tree[k];
    TreeBody& b = ws.bodies[k];
    if (j.revolute) {
      // R = E Rz(q)
      const double s = std::sin(q[k]), c = std::cos(q[k]);
      b.R.col(0) = c * j.E.col(0) + s * j.E.col(1);
      b.R.col(1) = c * j.E.col(1) - s * j.E.col(0);
      b.R.col(2) = j.E.col(2);
      b.p = j.p0;
    } else {
      b.R = j.E;
      b.p = j.p0 + q[k] * j.E.col(2);
    }
  }
}

namespace {

// CRBA with composite inertias (m, h = m c, I_o about the origin), from the
// leaves: H(k, k) = S^T I_k S + armature; the force F = I_k S moves up the
// ancestors i, H(i, k) = S_i^T F (upper triangle); then the parent takes I_k
// in its frame,
//   m_p += m,  h_p += R h + m p,
//   I_p += R I_o R^T + (2 p.y + m p.p) 1 - y p^T - p y^T - m p p^T  (y = R h).
void compositeStart(const TreeJoint& j, TreeBody& b) noexcept {
  b.m = j.mass;
  b.h = j.h;
  b.Io = j.Io;
}

// body k's step, once its children have added their composite inertias
void crbaStep(const Robot& robot, Workspace& ws, int k) noexcept {
  const std::vector<TreeJoint>& tree = robot.tree();
  const double armature = robot.model().armature[k];
  Eigen::MatrixXd& H = ws.H;
  const TreeJoint& j = tree[k];
  const TreeBody& b = ws.bodies[k];
  // F = I_k S: S = (0, z) for a revolute joint, (z, 0) for a prismatic one
  Vector3d F, N;
  if (j.revolute) {
    F = zCross(b.h);
    N = b.Io.col(2);
    H(k, k) = b.Io(2, 2) + armature;
  } else {
    F = Vector3d(0.0, 0.0, b.m);
    N = crossZ(b.h);
    H(k, k) = b.m + armature;
  }
  for (int i = k; tree[i].parent >= 0;) {
    const TreeBody& bi = ws.bodies[i];
    const int up = tree[i].parent;
    F = bi.R * F;
    if (tree[up].parent < 0) {
      // a root joint: of the moved moment only its z component is needed
      H(up, k) = tree[up].revolute ? bi.R.row(2).dot(N) + bi.p.x() * F.y() - bi.p.y() * F.x()
                                   : F.z();
      break;
    }
    N = bi.R * N + bi.p.cross(F);
    i = up;
    H(i, k) = tree[i].revolute ? N.z() : F.z();
  }
  if (j.parent < 0) return;
  TreeBody& P = ws.bodies[j.parent];
  const Vector3d y = b.R * b.h;
  // the symmetric update, its upper triangle first
  const Matrix3d RI = b.R * b.Io;
  const Vector3d& p = b.p;
  const double d = 2.0 * p.dot(y) + b.m * p.squaredNorm();
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c)
      P.Io(r, c) += RI.row(r).dot(b.R.row(c)) - y[r] * p[c] - p[r] * y[c] - b.m * p[r] * p[c] +
                    (r == c ? d : 0.0);
  P.Io(1, 0) = P.Io(0, 1);
  P.Io(2, 0) = P.Io(0, 2);
  P.Io(2, 1) = P.Io(1, 2);
  P.m += b.m;
  P.h += y + b.m * p;
}

// forward: the body's actual velocity v, w, the angular reference velocity
// wr, and the reference acceleration (a, alpha) including d/dt(S) terms:
//   w   = R^T w_p + z qd            (revolute)       v = R^T (v_p + w_p x p)
//   wr  = R^T wr_p + z qd_ref
//   alpha = R^T alpha_p + z qdd_ref + w x z qd_ref   a = R^T (a_p + alpha_p x p) + v x z qd_ref
// (prismatic: v += z qd, a += z qdd_ref + w x z qd_ref), the base moving with
// a = -g. The body force, at the CoM c as in dynamics.cpp's derivation:
//   F = m (a_c + wr x nu_c),  N_c = I_c alpha + (w x I_c wr + wr x I_c w - I_c (w x wr)) / 2
// with nu_c = v + w x c and a_c = a + alpha x c; N = N_c + c x F at the origin.
// For a symmetric I, (I a) x b + a x (I b) = (tr(I) 1 - I)(a x b), so that
//   N_c = I_c alpha + w x I_c wr - tr(I_c) (w x wr) / 2,
// one inertia product fewer.
// Only the angular part of the reference velocity enters B(v) vr at the CoM,
// so its linear part is never formed.
// backward: tau = z . N (revolute) or z . F (prismatic), and the parent takes
// (R F, R N + p x R F).
//
// one pass for both: kBias computes C(q, qd) qd + g(q) (qd_ref = qd,
// qdd_ref = 0), where wr = w, the qdd_ref terms vanish and the CoM moment is
// N_c = I_c alpha + w x I_c w, about a third less work; kMass runs the CRBA
// in the same backward sweep
template <bool kBias, bool kMass = false>
void passivityPass(const Robot& robot, Workspace& ws, const VectorIn& qd, const VectorIn& qd_ref,
                   const VectorIn& qdd_ref, VectorOut tau) noexcept {
  const std::vector<TreeJoint>& tree = robot.tree();
  const Vector3d g = robot.model().gravity.linear();
  const int n = static_cast<int>(tree.size());
  for (int k = 0; k < n; ++k) {
    const TreeJoint& j = tree[k];
    TreeBody& b = ws.bodies[k];
    if constexpr (kMass) compositeStart(j, b);
    if (j.parent < 0) {
      b.w.setZero();
      b.v.setZero();
      b.wr.setZero();
      b.alpha.setZero();
      b.a.noalias() = -(b.R.transpose() * g);
    } else {
      const TreeBody& P = ws.bodies[j.parent];
      b.w.noalias() = b.R.transpose() * P.w;
      b.v.noalias() = b.R.transpose() * (P.v + P.w.cross(b.p));
      if constexpr (!kBias) b.wr.noalias() = b.R.transpose() * P.wr;
      b.alpha.noalias() = b.R.transpose() * P.alpha;
      b.a.noalias() = b.R.transpose() * (P.a + P.alpha.cross(b.p));
    }
    const double qdr = kBias ? qd[k] : qd_ref[k];
    if (j.revolute) {
      b.w.z() += qd[k];
      if constexpr (!kBias) {
        b.wr.z() += qdr;
        b.alpha.z() += qdd_ref[k];
      }
      b.alpha += qdr * crossZ(b.w);
      b.a += qdr * crossZ(b.v);
    } else {
      b.v.z() += qd[k];
      if constexpr (!kBias) b.a.z() += qdd_ref[k];
      b.a += qdr * crossZ(b.w);
    }
    const Vector3d nu_c = b.v + b.w.cross(j.c);
    const Vector3d a_c = b.a + b.alpha.cross(j.c);
    if constexpr (kBias) {
      b.F = j.mass * (a_c + b.w.cross(nu_c));
      b.N = j.Ic * b.alpha + b.w.cross(j.Ic * b.w) + j.c.cross(b.F);
    } else {
      b.F = j.mass * (a_c + b.wr.cross(nu_c));
      b.N = j.Ic * b.alpha + b.w.cross(j.Ic * b.wr) - (0.5 * j.Ic.trace()) * b.w.cross(b.wr) +
            j.c.cross(b.F);
    }
  }
  for (int k = n - 1; k >= 0; --k) {
    const TreeJoint& j = tree[k];
    const TreeBody& b = ws.bodies[k];
    tau[k] = j.revolute ? b.N.z() : b.F.z();
    if (j.parent >= 0) {
      TreeBody& P = ws.bodies[j.parent];
      const Vector3d F = b.R * b.F;
      P.F += F;
      P.N += b.R * b.N + b.p.cross(F);
    }
    if constexpr (kMass) crbaStep(robot, ws, k);
  }
}

}  // namespace

void treePassivity(const Robot& robot, Workspace& ws, const VectorIn& qd, const VectorIn& qd_ref,
                   const VectorIn& qdd_ref, VectorOut tau) noexcept {
  passivityPass<false>(robot, ws, qd, qd_ref, qdd_ref, tau);
}

void treeBiasAndMassMatrix(const Robot& robot, Workspace& ws, const VectorIn& qd,
                           VectorOut bias) noexcept {
  passivityPass<true, true>(robot, ws, qd, qd, qd, bias);
}

void treeMassMatrix(const Robot& robot, Workspace& ws) noexcept {
  const std::vector<TreeJoint>& tree = robot.tree();
  const int n = static_cast<int>(tree.size());
  for (int k = 0; k < n; ++k) compositeStart(tree[k], ws.bodies[k]);
  for (int k = n - 1; k >= 0; --k) crbaStep(robot, ws, k);
}

void treeForwardDynamics(const Robot& robot, Workspace& ws, const VectorIn& q, const VectorIn& qd,
                         const VectorIn& tau, VectorOut qdd, const Eigen::VectorXd* extra) noexcept {
  treeKinematics(robot, ws, q);
  treeBiasAndMassMatrix(robot, ws, qd, ws.bias);
  if (extra) ws.H.diagonal() += *extra;
  qdd = tau - ws.bias;
  treeSolve(robot, ws, qdd);
}

// H = L^T D L with L unit lower triangular and the tree's sparsity (L(k, i)
// is non-zero only for i an ancestor of k), held in the upper triangle,
// L(k, i) in H(i, k); from the last row,
//   a = H(i, k) / H(k, k);  H(j, i) -= a H(j, k) for j = i and its ancestors;  H(i, k) = a.
// Then H x = b: L^T y = b (leaves first), y /= D, L x = y (root first).
void treeSolve(const Robot& robot, Workspace& ws, VectorOut b) noexcept {
  const std::vector<TreeJoint>& tree = robot.tree();
  Eigen::MatrixXd& H = ws.H;
  Eigen::VectorXd& d_inv = ws.d_inv;
  const int n = static_cast<int>(tree.size());
  // a serial arm (every parent the previous joint) takes the same arithmetic
  // on whole column segments, without chasing parent links
  bool chain = true;
  for (int k = 0; k < n; ++k) chain = chain && tree[k].parent == k - 1;
  if (chain) {
    double* h = H.data();  // column-major: H(i, k) = h[i + n k]
    for (int k = n - 1; k >= 0; --k) {
      double* hk = h + n * k;
      d_inv[k] = 1.0 / hk[k];
      for (int i = k - 1; i >= 0; --i) {
        double* hi = h + n * i;
        const double a = hk[i] * d_inv[k];
        for (int j = 0; j <= i; ++j) hi[j] -= a * hk[j];
        hk[i] = a;
      }
    }
    for (int k = n - 1; k > 0; --k) {
      const double* hk = h + n * k;
      for (int i = 0; i < k; ++i) b[i] -= hk[i] * b[k];
    }
    for (int k = 0; k < n; ++k) b[k] *= d_inv[k];
    for (int k = 1; k < n; ++k) {
      const double* hk = h + n * k;
      double sum = 0.0;
      for (int i = 0; i < k; ++i) sum += hk[i] * b[i];
      b[k] -= sum;
    }
    return;
  }
  for (int k = n - 1; k >= 0; --k) {
    d_inv[k] = 1.0 / H(k, k);  // final: only the rows below k change it
    for (int i = tree[k].parent; i >= 0; i = tree[i].parent) {
      const double a = H(i, k) * d_inv[k];
      for (int j = i; j >= 0; j = tree[j].parent) H(j, i) -= a * H(j, k);
      H(i, k) = a;
    }
  }
  for (int k = n - 1; k >= 0; --k)
    for (int i = tree[k].parent; i >= 0; i = tree[i].parent) b[i] -= H(i, k) * b[k];
  b.array() *= d_inv.array();
  for (int k = 0; k < n; ++k)
    for (int i = tree[k].parent; i >= 0; i = tree[i].parent) b[k] -= H(i, k) * b[i];
}

}  // namespace gtc::detail
