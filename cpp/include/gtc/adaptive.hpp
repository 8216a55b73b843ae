// gtc::AdaptiveController — the GTC with parameter adaptation (the part the
// paper leaves out "for clarity", Sec. 5, its refs. [5, 6]).
//
//   tau = Y(q, qd, qd_ref, qdd_ref) theta_hat - K q_err - H s        (12), Y theta = M qdd_ref + C qd_ref + g
//
// with Y the passivity regressor (gtc/regressor.hpp) and theta = (pi per body,
// armature, [viscous, Coulomb friction]). On the plant (1) with true theta and
// theta_tilde = theta_hat - theta:
//   M s_dot + (C + H) s + K q_err = Y theta_tilde + tau_ext
// so dV_GTC/dt = s^T Y theta_tilde - s^T H s - q_err^T K Omega q_err + s^T tau_ext.
//
// (a) gradient (Slotine and Li 1987; with K the adaptive GTC):
//   d/dt theta_hat = -Gamma Y^T s
//   V_a = V_GTC + 1/2 theta_tilde^T Gamma^-1 theta_tilde:  dV_a/dt = -s^T H s - q_err^T K Omega q_err
//   discretized by explicit Euler over dt (the leak below by its exact flow). Options: box bounds (a projection
//   in the Gamma^-1 metric: diagonal Gamma only), a dead zone, sigma leakage.
// (b) natural (Lee, Kwon and Park, IROS 2018): per body, on the pseudo-inertia
//   P = [[Sigma, h], [h^T, m]] (positive definite = physically consistent),
//   d/dt P_hat = -(1/gamma_b) P_hat G_b P_hat,   G_b symmetric 4x4 with <G_b, dP> = (Y^T s)_b^T dpi
//   V_b = V_GTC + sum_b gamma_b D(P_b || P_hat_b),
//   D(P || Q) = log det(Q P^-1) + tr(Q^-1 P) - 4 (the log-det Bregman divergence):
//   dV_b/dt = -s^T H s - q_err^T K Omega q_err as for (a). Discretized by the
//   exponential map, P+ = P^1/2 expm(-dt/gamma P^1/2 G P^1/2) P^1/2. Any factor
//   P = L L^T gives the same P+ = F F^T, F = L expm(-dt/(2 gamma) L^T G L), and as
//   L (L^T G L)^j = (P G)^j L for every j, F = expm(-dt/(2 gamma) P G) L, so that
//   P+ = B P B^T,  B = expm(-dt/(2 gamma) P G),
//   computed so, with no factorization: a congruence of P by a nonsingular B,
//   positive definite for every step.
//   A scalar parameter (armature, friction) is a 1x1 pseudo-inertia: p+ = p exp(-dt/gamma p y).
//   Under rounding, a step whose result has an eigenvalue below 1e-12 tr(P+) is
//   not taken (the block keeps its estimate; frozenSteps() counts them), so every
//   estimate stays numerically positive definite. The law's effective gain grows
//   with P_hat^2: a light body learning a heavy load needs a small gamma at first
//   and becomes fast (and, for too small a gamma, unstable in discrete time) later.
//
// Leakage sigma [1/s] pulls toward the initial estimate: -sigma (theta_hat - theta0)
// (gradient) and -sigma (P_hat - P0) (natural: the natural gradient of
// sigma gamma D(P0 || P_hat)). Its step is the exact flow of that linear term over
// dt, which cannot overshoot for any sigma dt (an explicit Euler step multiplies
// theta_hat - theta0 by 1 - sigma dt, which grows without bound for sigma dt > 2):
//   gradient: theta_tilde+ = e theta_tilde - (1 - e) / sigma Gamma Y^T s, e = exp(-sigma dt),
//     exact for Y^T s held over the period (the zero-order hold the Euler step assumes too;
//     sigma = 0: the Euler step);
//   natural: the exponential map of the Y^T s term, then P+ = P0 + e (P - P0), a convex
//     combination of two positive definite matrices (a first-order splitting).
// The dead zone [rad/s]: no Y^T s term while ||s|| <= dead_zone.
//
// Preconditions, checked at construction (std::invalid_argument naming the
// parameter): the GTC gains as in TrackingController (H diagonal or full: an
// inertia-scaled H would need the true M); Gamma symmetric positive definite
// (p_a x p_a, p_a >= 1 the adapted count); gamma > 0 per block; theta0 finite and, for the
// natural law, every adapted block positive definite; bounds with theta0 inside.
// Real time: torque() and parameterRate() are noexcept and allocation-free.
#pragma once

#include "gtc/controller.hpp"
#include "gtc/joint_controller.hpp"
#include "gtc/regressor.hpp"

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace gtc {

enum class AdaptationLaw : int { kGradient = 0, kNatural = 1 };

struct AdaptationOptions {
  AdaptationLaw law = AdaptationLaw::kGradient;
  double dt = 1e-3;  // control period [s], > 0
  // columns of Y: armature is always there (fixed at the model's unless adapted);
  // friction (viscous, Coulomb at qd_ref) optional
  bool friction = false;
  double coulomb_velocity = 0.01;  // [rad/s]
  // the indices into theta that adapt (sorted, unique); not set: every body and,
  // with friction, the friction columns; set and empty: refused (nothing would
  // adapt: that is the TrackingController). The natural law adapts whole bodies.
  std::optional<std::vector<int>> adapted;
  // gradient: (p_a, p_a) symmetric positive definite
  Eigen::MatrixXd Gamma;
  // natural: one gain > 0 per adapted block (bodies in order, then each
  // adapted scalar column), or one value for all
  Eigen::VectorXd gamma;
  // gradient: box bounds on the adapted parameters (p_a,), or empty
  Eigen::VectorXd lower, upper;
  double dead_zone = 0.0;  // [rad/s], >= 0
  double sigma = 0.0;      // [1/s], >= 0
};

class AdaptiveController : public JointController {
 public:
  // theta0: (p,), the initial estimate; empty: the robot's own model (and zero friction)
  AdaptiveController(const Robot& robot, const Gains& gains, const AdaptationOptions& options,
                     const Eigen::VectorXd& theta0 = Eigen::VectorXd(),
                     bool allow_uncertified = false);

  // the torque with the current estimate [Nm], (nv,), then one adaptation step
  // over dt. A non-finite input: Status::kNonFinite, the gravity torque of the
  // estimate when q is finite (zero otherwise), no adaptation. A non-finite
  // torque from finite inputs (an overflow, e.g. of a huge estimate):
  // Status::kNonFiniteResult, zero torque, no adaptation.
  Status torque(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                const VectorIn& qd_des, const VectorIn& qdd_des, VectorOut tau) noexcept override;

  // d/dt theta_hat of the continuous law at the current estimate, (p,); no step
  // (kNonFiniteResult when it overflows)
  Status parameterRate(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                       const VectorIn& qd_des, const VectorIn& qdd_des, VectorOut rate) noexcept;

  // the estimate, (p,): pi per body, armature (nv), [viscous (nv), Coulomb (nv)]
  const Eigen::VectorXd& parameters() const noexcept { return theta_; }
  const Eigen::VectorXd& initialParameters() const noexcept { return theta0_; }
  // back to theta0, the step counters to 0
  void reset() noexcept {
    theta_ = theta0_;
    frozen_steps_ = adaptation_steps_ = 0;
  }
  // a new estimate (kInvalidSize, kNonFinite, or kInvalidGains for a natural-law
  // block that is not positive definite; the estimate is then unchanged)
  Status setParameters(const VectorIn& theta) noexcept;

  const RegressorColumns& columns() const noexcept { return columns_; }
  const AdaptationOptions& options() const noexcept { return options_; }
  const Gains& gains() const noexcept { return gains_; }
  Certificate certificate() const noexcept { return certificate_; }
  const Internals& internals() const noexcept { return internals_; }  // V: NaN (needs the true M)
  const Robot& robot() const noexcept override { return robot_; }
  // natural law: block steps not taken because rounding would have left the cone
  // (a gain 1/gamma so large that one step leaves it), since construction or reset()
  long frozenSteps() const noexcept { return frozen_steps_; }
  // the steps tried since construction or reset(): per tick one per adapted block
  // (natural law) or one (gradient law); frozenSteps() == adaptationSteps() > 0:
  // nothing adapted
  long adaptationSteps() const noexcept { return adaptation_steps_; }
  // the adapted indices (sorted, unique), as resolved at construction
  const std::vector<int>& adapted() const noexcept { return *options_.adapted; }

 private:
  // one adapted block of the natural law: 10 parameters of a body, or 1 scalar
  struct Block {
    int start = 0;
    int size = 10;
    double gamma = 1.0;
  };
  Status errors(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                const VectorIn& qd_des, const VectorIn& qdd_des) noexcept;
  void rate(VectorOut out) noexcept;  // from Yt_s_ and theta_
  void gradientTerm() noexcept;       // ra_ = -Gamma (Y^T s) of the adapted parameters (gradient law)
  void step() noexcept;               // theta_ += one step over dt

  const Robot& robot_;
  RegressorWorkspace ws_;
  Gains gains_;
  AdaptationOptions options_;
  RegressorColumns columns_;
  Certificate certificate_ = Certificate::kNone;
  Internals internals_;
  std::vector<Block> blocks_;
  Eigen::VectorXd theta_, theta0_, Yt_s_, rate_, ya_, ra_, zero_, Hs_, tau_;
  bool gamma_diagonal_ = true;
  bool adapt_now_ = true;  // outside the dead zone
  long frozen_steps_ = 0, adaptation_steps_ = 0;
};

}  // namespace gtc
