// The adaptive GTC: gradient and natural (pseudo-inertia) adaptation laws.
#include "gtc/adaptive.hpp"

#include "gtc/errors.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace gtc {
namespace {

using Eigen::Matrix4d;
using Vector10 = Eigen::Matrix<double, 10, 1>;

// G, symmetric 4x4, with <G, P(dpi)> = tr(G P(dpi)) = y^T dpi for every dpi:
// G = [[tr(Y_I) 1 - Y_I, y_h / 2], [y_h^T / 2, y_m]], Y_I the symmetric matrix
// of the rotational entries (off-diagonals halved, as they appear twice)
Matrix4d gradientMatrix(const Eigen::Ref<const Vector10>& y) noexcept {
  Eigen::Matrix3d YI;
  YI << y[4], 0.5 * y[5], 0.5 * y[7], 0.5 * y[5], y[6], 0.5 * y[8], 0.5 * y[7], 0.5 * y[8], y[9];
  Matrix4d G;
  G.topLeftCorner<3, 3>() = YI.trace() * Eigen::Matrix3d::Identity() - YI;
  G.topRightCorner<3, 1>() = 0.5 * y.segment<3>(1);
  G.bottomLeftCorner<1, 3>() = 0.5 * y.segment<3>(1).transpose();
  G(3, 3) = y[0];
  return G;
}

// expm(X) of a 4x4 X by scaling and squaring of the Taylor series: X is halved k
// times until theta = ||Y||_1 <= 1/2 (Y = X / 2^k), the series up to the degree m
// is summed by Horner's rule, I + Y (I + Y/2 (I + ... (I + Y/m))) (m - 1 products),
// and the result is squared k times. m is the smallest degree with
// theta^(m+1) / (m+1)! <= 1e-17: as ||Y^j||_1 <= theta^j, the tail sum_{j>m} Y^j / j!
// has ||.||_1 <= theta^(m+1) / (m+1)! / (1 - theta / (m+2)) <= 1.2e-17, and
// ||expm(Y)||_1 >= 1 / ||expm(-Y)||_1 >= exp(-theta) >= 0.6, so the truncation is below
// rounding (2e-17 relative). theta <= 1/2 needs m <= 16 (0.5^17 / 17! = 2e-20); a
// slow adaptation step (theta ~ 1e-9) takes m = 1, E = I + Y with no product at all.
Matrix4d expm(const Matrix4d& X) noexcept {
  const double norm = X.cwiseAbs().colwise().sum().maxCoeff();
  if (!(norm <= 1e300)) return Matrix4d::Constant(std::numeric_limits<double>::quiet_NaN());
  const int k = norm > 0.5 ? static_cast<int>(std::ceil(std::log2(norm / 0.5))) : 0;
  const double scale = k > 0 ? std::ldexp(1.0, -k) : 1.0;
  const Matrix4d Y = scale * X;
  const double theta = scale * norm;
  int m = 1;
  for (double bound = 0.5 * theta * theta; bound > 1e-17 && m < 16; bound *= theta / (m + 1)) ++m;
  Matrix4d E = (1.0 / m) * Y;
  E.diagonal().array() += 1.0;
  for (int j = m - 1; j >= 1; --j) {
    E = ((1.0 / j) * Y * E).eval();
    E.diagonal().array() += 1.0;
  }
  for (int i = 0; i < k; ++i) E = (E * E).eval();
  return E;
}

// whether a symmetric 4x4 M is positive definite: the pivots of its elimination
// (M = L D L^T, no square roots) all > 0
bool positiveDefinite(Matrix4d M) noexcept {
  for (int j = 0; j < 4; ++j) {
    const double d = M(j, j);
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
    for (int i = j + 1; i < 4; ++i) {
      const double l = M(i, j) * inv;
      for (int c = j + 1; c <= i; ++c) M(i, c) -= l * M(c, j);
    }
  }
  return true;
}

double minEigenvalue(const Matrix4d& P) {
  return Eigen::SelfAdjointEigenSolver<Matrix4d>(P, Eigen::EigenvaluesOnly).eigenvalues()[0];
}

// the natural law's numerical margin inside the cone, relative to tr(P)
constexpr double kConeMargin = 1e-12;

[[noreturn]] void fail(const std::string& message) { throw std::invalid_argument(message); }

std::string num(double v) { return check::repr(v); }

}  // namespace

AdaptiveController::AdaptiveController(const Robot& robot, const Gains& gains,
                                       const AdaptationOptions& options,
                                       const Eigen::VectorXd& theta0, bool allow_uncertified)
    : robot_(robot), ws_(robot), gains_(gains), options_(options) {
  const int n = robot.nv(), N = numBodies(robot);
  columns_.armature = true;
  columns_.friction = options.friction;
  columns_.coulomb_velocity = options.coulomb_velocity;
  const int p = columns_.count(robot);

  // the GTC gains; H must not depend on the (estimated) inertia
  if (gains.H.form == DampingForm::kInertiaScaled)
    fail("H: expected a diagonal or full matrix, got InertiaScaled (H = alpha M(q) needs the true "
         "M(q), which the adaptive law estimates)");
  const GainCheck c = checkGains(robot, gains, allow_uncertified);
  if (c.status != Status::kOk) fail(c.message());
  certificate_ = c.certificate;

  // the law's scalars
  if (!(options.dt > 0.0) || !std::isfinite(options.dt))
    fail("dt: expected a finite value > 0 [s], got " + num(options.dt));
  if (options.friction && (!(options.coulomb_velocity > 0.0) || !std::isfinite(options.coulomb_velocity)))
    fail("coulomb_velocity: expected a finite value > 0 [rad/s], got " + num(options.coulomb_velocity));
  if (!(options.dead_zone >= 0.0) || !std::isfinite(options.dead_zone))
    fail("dead_zone: expected a finite value >= 0 [rad/s], got " + num(options.dead_zone));
  if (!(options.sigma >= 0.0) || !std::isfinite(options.sigma))
    fail("sigma: expected a finite value >= 0 [1/s], got " + num(options.sigma));

  // the initial estimate
  if (theta0.size() == 0) {
    theta0_ = inertialParameters(robot, columns_);
  } else {
    if (theta0.size() != p)
      fail("theta0: expected shape (" + std::to_string(p) + ",), got (" + std::to_string(theta0.size()) + ",)");
    theta0_ = theta0;
  }
  for (int i = 0; i < p; ++i)
    if (!std::isfinite(theta0_[i]))
      fail("theta0[" + std::to_string(i) + "]: expected a finite value, got " + num(theta0_[i]));

  // which parameters adapt: not set, every body [and the friction columns];
  // an empty set would adapt nothing
  if (!options_.adapted) {
    options_.adapted.emplace();
    for (int i = 0; i < 10 * N; ++i) options_.adapted->push_back(i);
    if (options.friction)
      for (int i = 10 * N + n; i < p; ++i) options_.adapted->push_back(i);
  }
  std::vector<int>& adapted = *options_.adapted;
  if (adapted.empty())
    fail("adapted: empty, nothing would adapt (an adaptive controller without adapted parameters "
         "is the TrackingController); leave it unset to adapt every body");
  for (std::size_t k = 0; k < adapted.size(); ++k) {
    const int i = adapted[k];
    if (i < 0 || i >= p || (k > 0 && i <= adapted[k - 1]))
      fail("adapted[" + std::to_string(k) + "]: expected sorted unique indices in [0, " +
           std::to_string(p) + "), got " + std::to_string(i));
  }
  const int pa = static_cast<int>(adapted.size());

  if (options.law == AdaptationLaw::kGradient) {
    if (options.gamma.size() != 0) fail("gamma: the gradient law takes Gamma, not gamma");
    const Eigen::MatrixXd& G = options.Gamma;
    if (G.rows() != pa || G.cols() != pa)
      fail("Gamma: expected shape (" + std::to_string(pa) + ", " + std::to_string(pa) +
           ") (one row per adapted parameter), got (" + std::to_string(G.rows()) + ", " +
           std::to_string(G.cols()) + ")");
    if (!G.allFinite()) fail("Gamma: expected finite values");
    const double scale = G.cwiseAbs().maxCoeff();
    if ((G - G.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
      fail("Gamma: expected a symmetric matrix");
    const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(G, Eigen::EigenvaluesOnly)
                            .eigenvalues()[0];
    if (!(lmin > 0.0))
      fail("Gamma: expected a positive definite matrix, got the smallest eigenvalue " + num(lmin));
    gamma_diagonal_ = (G - Eigen::MatrixXd(G.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
    // bounds: the box projection is the Gamma^-1-metric projection for diagonal Gamma only
    const bool lo = options.lower.size() != 0, hi = options.upper.size() != 0;
    if (lo || hi) {
      if (!gamma_diagonal_)
        fail(std::string(lo ? "lower" : "upper") +
             ": bounds need a diagonal Gamma (the box projection keeps V_a from increasing only then)");
      for (const auto& [name, b] : {std::pair<const char*, const Eigen::VectorXd*>{"lower", &options.lower},
                                    {"upper", &options.upper}}) {
        if (b->size() == 0) continue;
        if (b->size() != pa)
          fail(std::string(name) + ": expected shape (" + std::to_string(pa) +
               ",) (one per adapted parameter), got (" + std::to_string(b->size()) + ",)");
        for (int k = 0; k < pa; ++k)
          if (std::isnan((*b)[k])) fail(std::string(name) + "[" + std::to_string(k) + "]: expected a number, got nan");
      }
      if (!lo) options_.lower = Eigen::VectorXd::Constant(pa, -std::numeric_limits<double>::infinity());
      if (!hi) options_.upper = Eigen::VectorXd::Constant(pa, std::numeric_limits<double>::infinity());
      for (int k = 0; k < pa; ++k) {
        const double v = theta0_[adapted[k]], l = options_.lower[k], u = options_.upper[k];
        if (!(l <= u))
          fail("lower[" + std::to_string(k) + "]: expected <= upper (" + num(u) + "), got " + num(l));
        if (v < l || v > u)
          fail("theta0[" + std::to_string(adapted[k]) + "]: expected inside the bounds [" + num(l) +
               ", " + num(u) + "], got " + num(v));
      }
    }
  } else {
    if (options.Gamma.size() != 0) fail("Gamma: the natural law takes gamma, not Gamma");
    if (options.lower.size() != 0 || options.upper.size() != 0)
      fail(std::string(options.lower.size() != 0 ? "lower" : "upper") +
           ": bounds are for the gradient law; the natural law keeps every body physical by construction");
    // blocks: whole bodies, then scalar columns
    for (int k = 0; k < pa;) {
      const int i = adapted[k];
      if (i < 10 * N) {
        const int b = i / 10;
        const bool whole = i % 10 == 0 && k + 9 < pa && adapted[k + 9] == i + 9;
        if (!whole)
          fail("adapted: the natural law adapts whole bodies (all 10 parameters of body " +
               std::to_string(b) + "), got a part of it");
        blocks_.push_back({i, 10, 0.0});
        k += 10;
      } else {
        blocks_.push_back({i, 1, 0.0});
        k += 1;
      }
    }
    const Eigen::VectorXd& g = options.gamma;
    const int nb = static_cast<int>(blocks_.size());
    if (g.size() != 1 && g.size() != nb)
      fail("gamma: expected a scalar or shape (" + std::to_string(nb) +
           ",) (one per adapted body, then per adapted scalar column), got (" + std::to_string(g.size()) + ",)");
    for (int k = 0; k < g.size(); ++k)
      if (!(g[k] > 0.0) || !std::isfinite(g[k]))
        fail("gamma[" + std::to_string(k) + "]: expected a finite value > 0, got " + num(g[k]));
    for (int k = 0; k < nb; ++k) blocks_[k].gamma = g.size() == 1 ? g[0] : g[k];
    // the initial estimate inside the cone
    for (const Block& blk : blocks_) {
      if (blk.size == 10) {
        const double lmin = minEigenvalue(pseudoInertia(theta0_.segment<10>(blk.start)));
        if (!(lmin > 0.0))
          fail("theta0: body " + std::to_string(blk.start / 10) + " (theta0[" + std::to_string(blk.start) +
               ":" + std::to_string(blk.start + 10) + "]) is not physically consistent: its pseudo-inertia "
               "has the eigenvalue " + num(lmin) + " (expected a positive definite pseudo-inertia; the "
               "natural law cannot start outside the cone)");
      } else if (!(theta0_[blk.start] > 0.0)) {
        fail("theta0[" + std::to_string(blk.start) + "]: expected > 0 for the natural law (a scalar "
             "column is a 1x1 pseudo-inertia), got " + num(theta0_[blk.start]));
      }
    }
  }

  theta_ = theta0_;
  Yt_s_ = rate_ = Eigen::VectorXd::Zero(p);
  ya_ = ra_ = Eigen::VectorXd::Zero(pa);
  zero_ = Hs_ = tau_ = Eigen::VectorXd::Zero(n);
  for (Eigen::VectorXd* v : {&internals_.q_err, &internals_.qd_err, &internals_.s,
                             &internals_.qd_ref, &internals_.qdd_ref})
    v->setZero(n);
  internals_.V = std::numeric_limits<double>::quiet_NaN();
  internals_.V_star_defined = false;
}

Status AdaptiveController::errors(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                                  const VectorIn& qd_des, const VectorIn& qdd_des) noexcept {
  const int n = robot_.nv();
  if (q.size() != n || qd.size() != n || q_des.size() != n || qd_des.size() != n ||
      qdd_des.size() != n)
    return Status::kInvalidSize;
  if (!q.allFinite() || !qd.allFinite() || !q_des.allFinite() || !qd_des.allFinite() ||
      !qdd_des.allFinite())
    return Status::kNonFinite;
  // errors (2), reference trajectory (7), sliding variable (8)
  const Eigen::VectorXd& Omega = gains_.Omega;
  Internals& it = internals_;
  it.q_err = q - q_des;
  it.qd_err = qd - qd_des;
  it.qd_ref = qd_des - Omega.cwiseProduct(it.q_err);
  it.qdd_ref = qdd_des - Omega.cwiseProduct(it.qd_err);
  it.s = it.qd_err + Omega.cwiseProduct(it.q_err);
  adapt_now_ = !(options_.dead_zone > 0.0 && it.s.norm() <= options_.dead_zone);
  return Status::kOk;
}

Status AdaptiveController::torque(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                                  const VectorIn& qd_des, const VectorIn& qdd_des,
                                  VectorOut tau) noexcept {
  if (tau.size() != robot_.nv()) return Status::kInvalidSize;
  const Status st = errors(q, qd, q_des, qd_des, qdd_des);
  if (st == Status::kInvalidSize) return st;
  if (st == Status::kNonFinite) {
    // the safe torque: gravity compensation with the estimate, Y(q, 0, 0, 0) theta_hat
    if (q.size() == robot_.nv() && q.allFinite())
      passivityRegressorProducts(robot_, ws_, q, zero_, zero_, zero_, theta_, zero_, tau, Yt_s_, columns_);
    else
      tau.setZero();
    return Status::kNonFinite;
  }
  const Internals& it = internals_;

  // tau = Y theta_hat - K q_err - H s, and Y^T s for the law, in one pass
  const Status ps = passivityRegressorProducts(robot_, ws_, q, qd, it.qd_ref, it.qdd_ref, theta_,
                                               it.s, tau, Yt_s_, columns_);
  if (ps != Status::kOk) return ps;
  if (gains_.H.form == DampingForm::kFull) {
    Hs_.noalias() = gains_.H.full * it.s;
    tau -= gains_.K.cwiseProduct(it.q_err) + Hs_;
  } else {
    tau -= gains_.K.cwiseProduct(it.q_err) + gains_.H.diagonal.cwiseProduct(it.s);
  }
  // finite inputs may still overflow (e.g. a huge estimate): no torque, no step
  if (!tau.allFinite()) {
    tau.setZero();
    return Status::kNonFiniteResult;
  }
  step();
  return Status::kOk;
}

Status AdaptiveController::parameterRate(const VectorIn& q, const VectorIn& qd,
                                         const VectorIn& q_des, const VectorIn& qd_des,
                                         const VectorIn& qdd_des, VectorOut out) noexcept {
  if (out.size() != theta_.size()) return Status::kInvalidSize;
  const Status st = errors(q, qd, q_des, qd_des, qdd_des);
  if (st != Status::kOk) return st;
  const Internals& it = internals_;
  const Status ps = passivityRegressorProducts(robot_, ws_, q, qd, it.qd_ref, it.qdd_ref, theta_,
                                               it.s, tau_, Yt_s_, columns_);
  if (ps != Status::kOk) return ps;
  rate(out);
  return out.allFinite() ? Status::kOk : Status::kNonFiniteResult;
}

void AdaptiveController::gradientTerm() noexcept {
  const std::vector<int>& adapted = *options_.adapted;
  const int pa = static_cast<int>(adapted.size());
  for (int k = 0; k < pa; ++k) ya_[k] = adapt_now_ ? Yt_s_[adapted[k]] : 0.0;
  if (gamma_diagonal_)
    ra_ = -options_.Gamma.diagonal().cwiseProduct(ya_);
  else
    ra_.noalias() = -options_.Gamma * ya_;
}

void AdaptiveController::rate(VectorOut out) noexcept {
  const std::vector<int>& adapted = *options_.adapted;
  const double sigma = options_.sigma;
  out.setZero();
  if (options_.law == AdaptationLaw::kGradient) {
    // d/dt theta_hat = -Gamma Y^T s - sigma (theta_hat - theta0)
    const int pa = static_cast<int>(adapted.size());
    gradientTerm();
    for (int k = 0; k < pa; ++k)
      out[adapted[k]] = ra_[k] - sigma * (theta_[adapted[k]] - theta0_[adapted[k]]);
    return;
  }
  // natural: d/dt P_hat = -(1/gamma) P_hat G P_hat - sigma (P_hat - P0)
  for (const Block& b : blocks_) {
    if (b.size == 10) {
      const Matrix4d P = pseudoInertia(theta_.segment<10>(b.start));
      const Matrix4d P0 = pseudoInertia(theta0_.segment<10>(b.start));
      const Matrix4d G = adapt_now_ ? gradientMatrix(Yt_s_.segment<10>(b.start)) : Matrix4d::Zero();
      const Matrix4d dP = -(1.0 / b.gamma) * P * G * P - sigma * (P - P0);
      out.segment<10>(b.start) = parametersOfPseudoInertia(dP);
    } else {
      const double p = theta_[b.start], y = adapt_now_ ? Yt_s_[b.start] : 0.0;
      out[b.start] = -(1.0 / b.gamma) * p * p * y - sigma * (p - theta0_[b.start]);
    }
  }
}

void AdaptiveController::step() noexcept {
  const double dt = options_.dt, sigma = options_.sigma;
  // the leak's exact flow over dt: theta_tilde -> decay theta_tilde (no overshoot for any sigma dt)
  const double decay = std::exp(-sigma * dt);
  const std::vector<int>& adapted = *options_.adapted;
  if (options_.law == AdaptationLaw::kGradient) {
    // d/dt theta_tilde = -sigma theta_tilde - Gamma Y^T s with Y^T s held over dt (as the Euler
    // step holds it): theta_tilde+ = decay theta_tilde + phi (-Gamma Y^T s),
    // phi = (1 - decay) / sigma (dt for sigma = 0); then the box projection
    ++adaptation_steps_;
    const double phi = sigma > 0.0 ? -std::expm1(-sigma * dt) / sigma : dt;
    const int pa = static_cast<int>(adapted.size());
    gradientTerm();
    const bool bounded = options_.lower.size() != 0;
    for (int k = 0; k < pa; ++k) {
      double& v = theta_[adapted[k]];
      const double v0 = theta0_[adapted[k]];
      v = v0 + decay * (v - v0) + phi * ra_[k];
      if (bounded) v = std::min(std::max(v, options_.lower[k]), options_.upper[k]);
    }
    return;
  }
  // natural: the exponential map of the Y^T s term, P+ = L expm(-dt/gamma L^T G L) L^T,
  // then the leak's exact flow P+ = P0 + decay (P+ - P0), positive definite (a convex
  // combination of two positive definite matrices)
  for (const Block& b : blocks_) {
    ++adaptation_steps_;
    if (b.size == 1) {
      const double p = theta_[b.start], p0 = theta0_[b.start];
      const double next = p * std::exp(-dt / b.gamma * p * (adapt_now_ ? Yt_s_[b.start] : 0.0));
      double& v = theta_[b.start];
      if (next > 0.0 && std::isfinite(next))
        v = next;
      else
        ++frozen_steps_;
      if (sigma > 0.0) v = p0 + decay * (v - p0);
      continue;
    }
    const auto leak = [&] {
      if (sigma <= 0.0) return;
      auto v = theta_.segment<10>(b.start);
      v = theta0_.segment<10>(b.start) + decay * (v - theta0_.segment<10>(b.start));
    };
    if (!adapt_now_) {
      leak();
      continue;
    }
    const Matrix4d G = gradientMatrix(Yt_s_.segment<10>(b.start));
    if (G.isZero(0.0)) {  // a step of nothing (s = 0): the estimate exactly as it was
      leak();
      continue;
    }
    // P+ = B P B^T, B = expm(-dt/(2 gamma) P G): the exponential map without a factor
    // of P (gtc/adaptive.hpp); a congruence of P by a nonsingular B, positive definite
    // by construction (symmetrized against rounding)
    const Matrix4d P = pseudoInertia(theta_.segment<10>(b.start));
    const Matrix4d B = expm((-0.5 * dt / b.gamma) * P * G);
    Matrix4d next = B * P * B.transpose();
    next = 0.5 * (next + next.transpose()).eval();
    // under rounding, a step so large that an eigenvalue falls below 1e-12 tr(P)
    // would not survive the conversion to parameters: it is not taken (nor is any
    // step from a P that is not positive definite, which the law never leaves)
    if (!next.allFinite() ||
        !positiveDefinite(next - kConeMargin * next.trace() * Matrix4d::Identity()))
      ++frozen_steps_;
    else
      theta_.segment<10>(b.start) = parametersOfPseudoInertia(next);
    leak();
  }
}

Status AdaptiveController::setParameters(const VectorIn& theta) noexcept {
  if (theta.size() != theta_.size()) return Status::kInvalidSize;
  if (!theta.allFinite()) return Status::kNonFinite;
  for (const Block& b : blocks_) {
    if (b.size == 1) {
      if (!(theta[b.start] > 0.0)) return Status::kInvalidGains;
      continue;
    }
    if (!positiveDefinite(pseudoInertia(theta.segment<10>(b.start)))) return Status::kInvalidGains;
  }
  theta_ = theta;
  return Status::kOk;
}

}  // namespace gtc
