#include "gtc/elastic_plant.hpp"

#include "gtc/errors.hpp"

#include "tree_dynamics.hpp"


#include <Eigen/Eigenvalues>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace gtc {
namespace {

std::string str(double x) { return check::repr(x); }

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

[[noreturn]] void fail(const std::string& message) { throw std::invalid_argument(message); }

// a (nv,) parameter: empty -> fill; else finite and > 0 (positive) or >= 0
Eigen::VectorXd parameter(const char* name, const Eigen::VectorXd& v, int n, bool positive,
                          bool required, double fill) {
  if (v.size() == 0) {
    require(!required, std::string(name) + ": required, expected shape (" + std::to_string(n) +
                           ",), got (0,)");
    return Eigen::VectorXd::Constant(n, fill);
  }
  check::size(name, v.size(), n);
  for (int i = 0; i < n; ++i) {
    const bool ok = std::isfinite(v[i]) && (positive ? v[i] > 0 : v[i] >= 0);
    require(ok, std::string(name) + "[" + std::to_string(i) + "]: expected a finite value " +
                    (positive ? "> 0" : ">= 0") + ", got " + str(v[i]));
  }
  return v;
}

}  // namespace

double springModeFrequency(const Robot& robot, const VectorIn& q, const VectorIn& stiffness,
                           const VectorIn& motor_inertia) {
  const int n = robot.nv();
  check::vector("q", q, n);
  Workspace ws(robot);
  Eigen::MatrixXd M(n, n);
  checked::massMatrix(robot, ws, q, M);
  const Eigen::MatrixXd Minv = M.llt().solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::VectorXd k = stiffness.cwiseSqrt();
  Eigen::MatrixXd A = k.asDiagonal() * Minv * k.asDiagonal();
  A.diagonal() += stiffness.cwiseQuotient(motor_inertia);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues()[n - 1]));
}

ElasticPlant::ElasticPlant(const Robot& robot, const PlantOptions& options,
                           const ElasticOptions& elastic)
    : robot_(robot), options_(options), elastic_(elastic), ws_(robot), rng_(options.seed) {
  checkPlantOptions(robot, options);
  const int n = n_ = robot.nv();
  const ElasticOptions& e = elastic;
  require(options.substeps == 1,
          "substeps: the elastic plant chooses its own (elastic substeps), expected the default 1, got " +
              std::to_string(options.substeps));
  require(options.integrator == Integrator::kRK4,
          "integrator: the elastic plant has its own (elastic integrator), expected the default rk4");

  // parameters
  K_ = parameter("stiffness", e.stiffness, n, true, true, 0.0);
  B_ = parameter("motor_inertia", e.motor_inertia, n, true, true, 0.0);
  D_ = parameter("damping", e.damping, n, false, false, 0.0);
  mv_ = parameter("motor_viscous", e.motor_viscous, n, false, false, 0.0);
  mc_ = parameter("motor_coulomb", e.motor_coulomb, n, false, false, 0.0);
  const Eigen::VectorXd Bt = parameter("shaped_inertia", e.shaped_inertia, n, true, false, 0.0);
  r_.setOnes(n);  // B B_theta^-1; 1: no shaping
  if (e.shaped_inertia.size()) r_ = B_.cwiseQuotient(Bt);
  Dt_ = parameter("torque_damping", e.torque_damping, n, false, false, 0.0);
  lv_ = options.viscous.size() ? options.viscous : Eigen::VectorXd::Zero(n);
  lc_ = options.coulomb.size() ? options.coulomb : Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd N = parameter("gear_ratio", e.gear_ratio, n, true, false, 1.0);

  // the torque loop's rate
  require(std::isfinite(e.torque_rate) && e.torque_rate > 0,
          "torque_rate: expected a finite value > 0 [Hz], got " + str(e.torque_rate));
  const double ratio = e.torque_rate * options.dt;
  const double whole = std::round(ratio);
  require(whole >= 1 && std::abs(ratio - whole) <= 1e-9 * std::max(1.0, ratio),
          "torque_rate: expected a rate whose period divides the control period dt = " +
              str(options.dt) + " s (torque_rate * dt a whole number >= 1), got " +
              str(e.torque_rate) + " Hz (torque_rate * dt = " + str(ratio) + ")");
  // the work bound, before the count becomes an int
  require(whole <= static_cast<double>(kMaxStepsPerTick),
          "torque_rate: " + str(e.torque_rate) + " Hz is " + str(whole) +
              " torque-loop periods per control period dt = " + str(options.dt) +
              " s, each at least one integrator step (a forward dynamics): more than the bound of " +
              std::to_string(kMaxStepsPerTick) + " steps per control period (kMaxStepsPerTick)");
  inner_steps_ = static_cast<int>(whole);
  h_inner_ = options.dt / inner_steps_;
  require(std::isfinite(e.torque_noise_std) && e.torque_noise_std >= 0,
          "torque_noise_std: expected a finite value >= 0 [Nm], got " + str(e.torque_noise_std));
  require(std::isfinite(e.torque_derivative_cutoff) && e.torque_derivative_cutoff > 0,
          "torque_derivative_cutoff: expected a finite value > 0 [Hz], got " +
              str(e.torque_derivative_cutoff));
  const double wc = 2.0 * M_PI * e.torque_derivative_cutoff;
  tau_dot_gain_ = h_inner_ * wc / (1.0 + h_inner_ * wc);
  require(e.encoder_counts >= 0,
          "encoder_counts: expected a whole number >= 0 (0: exact), got " +
              std::to_string(e.encoder_counts));
  quantum_.setZero(n);
  if (e.encoder_counts > 0) {
    const double link_quantum = 2.0 * M_PI / static_cast<double>(e.encoder_counts);
    for (int i = 0; i < n; ++i)
      quantum_[i] = e.position_sensor == PositionSensor::kMotor ? link_quantum / N[i] : link_quantum;
  }

  // the stiffest spring mode over the workspace: q = 0 (clamped into the
  // limits) and 64 seeded random configurations in the joint-limit box
  require(e.substeps >= 0, "substeps: expected a whole number >= 0 (0: automatic), got " +
                               std::to_string(e.substeps));
  require(std::isfinite(e.max_step_omega) && e.max_step_omega > 0,
          "max_step_omega: expected a finite value > 0, got " + str(e.max_step_omega));
  {
    std::mt19937_64 rng(12345);
    const Eigen::VectorXd& lo = robot.positionLower();
    const Eigen::VectorXd& hi = robot.positionUpper();
    Eigen::VectorXd q(n);
    Eigen::MatrixXd M(n, n);
    const Eigen::VectorXd k = K_.cwiseSqrt();
    double lam_d = 0.0;  // the damping rate for RK4
    for (int s = 0; s <= 64; ++s) {
      for (int i = 0; i < n; ++i) {
        const double a = std::isfinite(lo[i]) ? lo[i] : -M_PI;
        const double b = std::isfinite(hi[i]) ? hi[i] : M_PI;
        q[i] = s == 0 ? std::min(std::max(0.0, a), b)
                      : a + (b - a) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
      }
      checked::massMatrix(robot, ws_, q, M);
      const Eigen::MatrixXd W = M.llt().solve(Eigen::MatrixXd::Identity(n, n)) +
                                Eigen::MatrixXd(B_.cwiseInverse().asDiagonal());
      const Eigen::MatrixXd A = k.asDiagonal() * W * k.asDiagonal();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A, Eigen::EigenvaluesOnly);
      omega_max_ = std::max(omega_max_, std::sqrt(std::max(0.0, eig.eigenvalues()[n - 1])));
      const Eigen::VectorXd d = D_.cwiseSqrt();
      const Eigen::MatrixXd Ad = d.asDiagonal() * W * d.asDiagonal();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigd(Ad, Eigen::EigenvaluesOnly);
      lam_d = std::max(lam_d, eigd.eigenvalues()[n - 1]);
    }
    omega_max_ *= 1.1;
    lam_d *= 1.1;
    const double rho = e.integrator == ElasticIntegrator::kRK4 ? std::max(omega_max_, lam_d)
                                                                 : omega_max_;
    // the work, counted in doubles before anything is cast: inner periods times substeps
    const double per_inner =
        e.substeps > 0 ? static_cast<double>(e.substeps)
                       : std::max(1.0, std::ceil(h_inner_ * rho / e.max_step_omega));
    const double per_tick = per_inner * inner_steps_;
    if (!(per_tick <= static_cast<double>(kMaxStepsPerTick))) {
      // what sets the step: the stiffest spring mode, or (RK4) the damping rate
      const std::string rate =
          rho > omega_max_ ? "the damping rate " + str(rho) + " 1/s of damping over motor_inertia and the link"
                           : "omega_max = " + str(omega_max_) +
                                 " rad/s, the stiffest spring mode of stiffness, motor_inertia and the link";
      const std::string why =
          e.substeps > 0 ? "substeps: " + std::to_string(e.substeps) + " substeps"
                         : "max_step_omega: " + str(e.max_step_omega) + " (h rho <= " + str(e.max_step_omega) +
                               " with " + rate + ") needs " + str(per_inner) + " substeps";
      fail(why + " per torque-loop period, times " + std::to_string(inner_steps_) +
           " torque-loop periods (torque_rate " + str(e.torque_rate) + " Hz, dt = " + str(options.dt) +
           " s), is " + str(per_tick) + " integrator steps per control period, more than the bound of " +
           std::to_string(kMaxStepsPerTick) + " (kMaxStepsPerTick)");
    }
    substeps_ = static_cast<int>(per_inner);
  }
  h_ = h_inner_ / substeps_;
  // trapezoidal constants of the step h
  G_ = h_ * (0.25 * h_ * K_ + 0.5 * D_);
  Bm_ = B_ + 0.5 * h_ * mv_ + G_;
  Sdiag_ = 0.5 * h_ * lv_ + G_ - G_.cwiseProduct(G_).cwiseQuotient(Bm_);

  for (Eigen::VectorXd* v :
       {&q_, &qd_, &th_, &thd_, &u_, &ext_, &hold_ext_, &tau_m_, &tau_m_sum_, &tau_applied_,
        &tau_ext_, &b_, &a_prev_, &wa_prev_, &rw_, &vn_, &wn_, &qs_, &vs_, &ths_, &ws2_, &tmp_, &f_, &k1q_, &k1v_,
        &k1t_, &k1w_, &k2q_, &k2v_, &k2t_, &k2w_, &k3q_, &k3v_, &k3t_, &k3w_, &k4q_, &k4v_, &k4t_,
        &k4w_, &tau_meas_, &tau_meas_prev_, &tau_dot_, &q_meas_})
    v->setZero(n);
  J_.setZero(6, n);
  sensor_ = JointSensor(n, options.velocity, options.dt, options.velocity_cutoff,
                        options.qd_noise_std, options.delay_ticks);
  saturated_ticks_.setZero(n);
  for (Eigen::VectorXd* v : {&state_.theta, &state_.theta_d, &state_.tau_J, &state_.tau_m})
    v->setZero(n);
}

double ElasticPlant::quantize(double x, int i) const noexcept {
  const double dq = quantum_[i];
  return dq > 0 ? dq * std::round(x / dq) : x;
}

const Eigen::VectorXd& ElasticPlant::measuredQ() const noexcept { return sensor_.q(); }

const Eigen::VectorXd& ElasticPlant::measuredQd() const noexcept { return sensor_.qd(); }

void ElasticPlant::readTorque() noexcept {
  const double sd = elastic_.torque_noise_std;
  for (int i = 0; i < n_; ++i) {
    const double tau_J = K_[i] * (th_[i] - q_[i]) + D_[i] * (thd_[i] - qd_[i]);
    tau_meas_[i] = tau_J + (sd > 0 ? sd * normal_(rng_) : 0.0);
  }
}

void ElasticPlant::sense() noexcept {
  // the torque sensor and its derivative estimate
  readTorque();
  if (elastic_.torque_derivative == TorqueDerivative::kTrue) {
    tau_dot_ = K_.cwiseProduct(thd_ - qd_);
  } else {
    tmp_ = (tau_meas_ - tau_meas_prev_) / h_inner_;
    tau_dot_ += tau_dot_gain_ * (tmp_ - tau_dot_);
  }
  tau_meas_prev_ = tau_meas_;
}

void ElasticPlant::measurePosition() noexcept {
  // link position: motor encoder minus the spring deflection, or a link encoder
  const double sd = options_.q_noise_std;
  for (int i = 0; i < n_; ++i) {
    const double p = elastic_.position_sensor == PositionSensor::kMotor
                         ? quantize(th_[i], i) - tau_meas_[i] / K_[i]
                         : quantize(q_[i], i);
    q_meas_[i] = p + (sd > 0 ? sd * normal_(rng_) : 0.0);
  }
}

void ElasticPlant::measure() noexcept {
  measurePosition();
  sensor_.update(q_meas_, qd_, rng_, normal_);
}

void ElasticPlant::updateState() noexcept {
  state_.theta = th_;
  state_.theta_d = thd_;
  state_.tau_J = K_.cwiseProduct(th_ - q_) + D_.cwiseProduct(thd_ - qd_);
}

Status ElasticPlant::resetElastic(const VectorIn& q, const VectorIn& qd, const VectorIn& theta,
                                  const VectorIn& theta_d) noexcept {
  if (q.size() != n_ || qd.size() != n_ || theta.size() != n_ || theta_d.size() != n_)
    return Status::kInvalidSize;
  if (!q.allFinite() || !qd.allFinite() || !theta.allFinite() || !theta_d.allFinite())
    return Status::kNonFinite;
  q_ = q;
  qd_ = qd;
  th_ = theta;
  thd_ = theta_d;
  t_ = 0.0;
  // the link acceleration now (the trapezoidal rule's first midpoint prediction)
  f_ = K_.cwiseProduct(th_ - q_) + D_.cwiseProduct(thd_ - qd_);
  detail::treeForwardDynamics(robot_, ws_, q_, qd_, f_, a_prev_);
  wa_prev_ = -f_.cwiseQuotient(B_);  // the motor's, with tau_m = 0
  rng_.seed(options_.seed);
  normal_.reset();
  tau_applied_.setZero();
  tau_ext_.setZero();
  tau_m_.setZero();
  state_.tau_m.setZero();
  saturated_ = false;
  saturated_ticks_.setZero();
  // the first sensor reading; the derivative estimate starts at rest
  readTorque();
  tau_meas_prev_ = tau_meas_;
  if (elastic_.torque_derivative == TorqueDerivative::kTrue) tau_dot_ = K_.cwiseProduct(thd_ - qd_);
  else tau_dot_.setZero();
  // the first measurement fills the delay line; the filtered velocity starts at qd
  measurePosition();
  sensor_.reset(q_meas_, qd_);
  updateState();
  return Status::kOk;
}

Status ElasticPlant::reset(const VectorIn& q, const VectorIn& qd) noexcept {
  if (q.size() != n_ || qd.size() != n_) return Status::kInvalidSize;
  if (!q.allFinite() || !qd.allFinite()) return Status::kNonFinite;
  // the spring torque that holds the link at zero acceleration
  qs_ = q;
  vs_ = qd;
  detail::treeKinematics(robot_, ws_, qs_);
  detail::treeBiasAndMassMatrix(robot_, ws_, vs_, b_);  // b = C qd + g (M unused)
  ths_ = qs_ + b_.cwiseQuotient(K_);
  return resetElastic(q, qd, ths_, qd);
}

void ElasticPlant::externalTorque(double t, Eigen::VectorXd& out) noexcept {
  out = hold_ext_;
  addSpringTorques(robot_, ws_, options_.springs, q_, qd_, t, J_, out);
}

void ElasticPlant::trapezoidal(double h) noexcept {
  // the trapezoidal rule on the linear spring-damper, for the link velocity step
  // a = (v+ - v) / h with the motor row (diagonal) eliminated:
  //   M (v+ - v) = h (f - C qd - g + K e) + G (d + d+) - h lv (v + v+) / 2
  //   B (w+ - w) = h (tau_m - tau_c - K e) - G (d + d+) - h mv (w + w+) / 2
  // e = theta - q, d = w - v, f = tau_ext - link Coulomb, G = h (h K / 4 + D / 2):
  //   (M + diag(S)) a = f + K e + (G d + G rw / Bm - (G - G^2 / Bm + h lv) v) / h - C qd - g,
  //   w+ = (rw + G v+) / Bm,   S = G - G^2 / Bm + h lv / 2,   Bm = B + h mv / 2 + G,
  // one forward dynamics of the model with S added to its armature, at the midpoint
  // predicted from the last substep's acceleration (second order)
  // (the Coulomb friction too, at the predicted midpoint velocities)
  const double vc = options_.coulomb_velocity;
  qs_ = q_ + 0.5 * h * qd_ + 0.125 * h * h * a_prev_;
  vs_ = qd_ + 0.5 * h * a_prev_;
  for (int i = 0; i < n_; ++i) {
    const double e = th_[i] - q_[i];
    const double d = thd_[i] - qd_[i];
    const double w_mid = thd_[i] + 0.5 * h * wa_prev_[i];
    rw_[i] = (B_[i] - 0.5 * h * mv_[i]) * thd_[i] +
             h * (tau_m_[i] - mc_[i] * std::tanh(w_mid / vc) - K_[i] * e) - G_[i] * d;
    f_[i] = ext_[i] - lc_[i] * std::tanh(vs_[i] / vc) + K_[i] * e +
            (G_[i] * d + G_[i] * rw_[i] / Bm_[i] -
             (G_[i] - G_[i] * G_[i] / Bm_[i] + h * lv_[i]) * qd_[i]) / h;
  }
  // (M + diag(S)) a = f - C qd - g
  detail::treeForwardDynamics(robot_, ws_, qs_, vs_, f_, a_prev_, &Sdiag_);
  vn_ = qd_ + h * a_prev_;
  wn_ = (rw_ + G_.cwiseProduct(vn_)).cwiseQuotient(Bm_);
  wa_prev_ = (wn_ - thd_) / h;
  q_ += 0.5 * h * (qd_ + vn_);
  th_ += 0.5 * h * (thd_ + wn_);
  qd_ = vn_;
  thd_ = wn_;
}

void ElasticPlant::derivative(const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                              const Eigen::VectorXd& th, const Eigen::VectorXd& w,
                              Eigen::VectorXd& a, Eigen::VectorXd& wd) noexcept {
  const double vc = options_.coulomb_velocity;
  for (int i = 0; i < n_; ++i) {
    const double tau_J = K_[i] * (th[i] - q[i]) + D_[i] * (w[i] - v[i]);
    f_[i] = tau_J + ext_[i] - lv_[i] * v[i] - lc_[i] * std::tanh(v[i] / vc);
    wd[i] = (tau_m_[i] - tau_J - mv_[i] * w[i] - mc_[i] * std::tanh(w[i] / vc)) / B_[i];
  }
  detail::treeForwardDynamics(robot_, ws_, q, v, f_, a);
}

void ElasticPlant::rk4(double h) noexcept {
  derivative(q_, qd_, th_, thd_, k1v_, k1w_);
  qs_ = q_ + 0.5 * h * qd_;
  vs_ = qd_ + 0.5 * h * k1v_;
  ths_ = th_ + 0.5 * h * thd_;
  ws2_ = thd_ + 0.5 * h * k1w_;
  k2q_ = vs_;
  k2t_ = ws2_;
  derivative(qs_, vs_, ths_, ws2_, k2v_, k2w_);
  qs_ = q_ + 0.5 * h * k2q_;
  vs_ = qd_ + 0.5 * h * k2v_;
  ths_ = th_ + 0.5 * h * k2t_;
  ws2_ = thd_ + 0.5 * h * k2w_;
  k3q_ = vs_;
  k3t_ = ws2_;
  derivative(qs_, vs_, ths_, ws2_, k3v_, k3w_);
  qs_ = q_ + h * k3q_;
  vs_ = qd_ + h * k3v_;
  ths_ = th_ + h * k3t_;
  ws2_ = thd_ + h * k3w_;
  k4q_ = vs_;
  k4t_ = ws2_;
  derivative(qs_, vs_, ths_, ws2_, k4v_, k4w_);
  q_ += (h / 6.0) * (qd_ + 2.0 * k2q_ + 2.0 * k3q_ + k4q_);
  th_ += (h / 6.0) * (thd_ + 2.0 * k2t_ + 2.0 * k3t_ + k4t_);
  qd_ += (h / 6.0) * (k1v_ + 2.0 * k2v_ + 2.0 * k3v_ + k4v_);
  thd_ += (h / 6.0) * (k1w_ + 2.0 * k2w_ + 2.0 * k3w_ + k4w_);
}

Status ElasticPlant::step(const VectorIn& tau_cmd, const VectorIn& tau_ext_joint) noexcept {
  if (tau_cmd.size() != n_ || tau_ext_joint.size() != n_) return Status::kInvalidSize;
  if (!tau_cmd.allFinite() || !tau_ext_joint.allFinite()) return Status::kNonFinite;
  const PlantOptions& o = options_;

  // saturation of the commanded joint torque u
  tau_applied_ = tau_cmd;
  saturated_ = false;
  if (o.torque_limit.size() > 0) {
    for (int i = 0; i < n_; ++i) {
      const double lim = o.torque_limit[i];
      if (std::abs(tau_applied_[i]) > lim) {
        tau_applied_[i] = std::copysign(lim, tau_applied_[i]);
        saturated_ = true;
        ++saturated_ticks_[i];
      }
    }
  }
  hold_ext_ = tau_ext_joint;
  tau_m_sum_.setZero();

  for (int j = 0; j < inner_steps_; ++j) {
    // the torque loop on the latest sensor reading, held over the inner period
    for (int i = 0; i < n_; ++i)
      tau_m_[i] = r_[i] * (tau_applied_[i] - Dt_[i] / K_[i] * tau_dot_[i]) +
                  (1.0 - r_[i]) * tau_meas_[i];
    tau_m_sum_ += tau_m_;
    for (int k = 0; k < substeps_; ++k) {
      // the external torque of this substep, at its start
      externalTorque(t_ + j * h_inner_ + k * h_, ext_);
      if (j == 0 && k == 0) tau_ext_ = ext_;
      if (elastic_.integrator == ElasticIntegrator::kRK4) rk4(h_);
      else trapezoidal(h_);
    }
    sense();
  }
  t_ += o.dt;
  if (!q_.allFinite() || !qd_.allFinite() || !th_.allFinite() || !thd_.allFinite())
    return Status::kNonFinite;
  state_.tau_m = tau_m_sum_ / inner_steps_;
  updateState();
  measure();
  return Status::kOk;
}

}  // namespace gtc
