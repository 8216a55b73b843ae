// gtc::ElasticPlant — an arm with elastic joints (Spong's model) behind a
// joint torque controller: the LWR's torque interface as the GTC sees it.
//
// Per joint i, link position q, motor position theta (reflected through the
// gear, in joint coordinates):
//
//   M(q) qdd + C(q, qd) qd + g(q) = tau_J + tau_ext - tau_f,link(qd)
//   B theta_dd + tau_J            = tau_m - tau_f,motor(theta_d)
//   tau_J = K_J (theta - q) + D_J (theta_d - qd)          (the joint torque)
//
// with K_J the joint stiffness, D_J its damping, B = N^2 J_m the reflected
// rotor inertia, tau_f = viscous v + coulomb tanh(v / coulomb_velocity).
// The link model M, C, g is the robot's own (its armature, if any, stays on
// the link side).
//
// Joint torque controller (inner loop, torque_rate [Hz], zero-order hold):
// at each inner tick it reads the torque sensor tau_J~ (tau_J plus noise)
// and its derivative estimate tau_J_dot~, and sets the motor torque
//
//   tau_m = B B_theta^-1 (u - D K_J^-1 tau_J_dot~) + (I - B B_theta^-1) tau_J~
//
// for the commanded joint torque u (the GTC's tau, held over the control
// period). This is the motor-inertia shaping of Albu-Schaeffer, Ott and
// Hirzinger (IJRR 2007) and Ott et al. (T-RO 2008), written for the joint
// torque tau_J of this model, which includes the joint damping (their
// tau + D K^-1 tau_dot with D their physical damping), plus a torque-derivative
// damping D. With ideal sensing and the link locked (q = const) it gives the
// linear design
//
//   B_theta theta_dd + tau_J + D K_J^-1 tau_J_dot = u,
//
// a second-order torque loop: natural frequency sqrt(K_J / B_theta), damping
// (D + D_J) / (2 sqrt(K_J B_theta)) (for D D_J << K_J B_theta). With a free
// link, below the spring mode the arm moves as a rigid one with armature
// B_theta: the torque loop scales the motor inertia the link sees.
// D = 0 is Albu-Schaeffer's law; B_theta = B and D = 0 is no torque loop
// (tau_m = u). tau_J_dot~ is a first-order low-pass (torque_derivative_cutoff)
// of the difference of successive sensor readings, or (kTrue) the exact
// K_J (theta_d - qd) (the spring part of the derivative).
//
// Timing: the sensors are read at the end of each inner period (and at
// reset); the torque loop uses the latest reading; u and tau_ext are held
// over the control period dt, tau_m over each inner period dt / inner_steps
// (torque_rate dt must be a whole number, checked).
//
// Measurement (what the outer controller sees, at the end of a step):
//   kMotor (the LWR): q~ = Q(theta) - tau_J~ / K_J, Q the motor encoder
//     (quantum 2 pi / (encoder_counts N) at the joint; exact if counts = 0);
//   kLink: q~ = Q(q), a link-side encoder (quantum 2 pi / encoder_counts);
// then the rigid plant's options on top: q noise, the velocity (true link
// velocity, noisy, or a filtered difference of q~) and a delay in ticks.
// Torque limits clamp u. External joint torques and frame pushes act on the
// link side, as in gtc::Plant.
//
// Integration (chosen by measurement; benchmarks/bench_elastic.cpp). The
// spring mode is stiff: omega_max^2 = lambda_max(K_J^1/2 (M(q)^-1 + B^-1) K_J^1/2)
// (the brief's K_J (1/B + 1/m_min), with 1/m_min the largest eigenvalue of the
// stiffness-weighted M^-1) is about (1.1e4 rad/s)^2 on the identified LWR and
// (1.5e4 rad/s)^2 on the CAD set (link 7 about its axis: 1.2e-4, 7e-5 kg m^2),
// and D_J / m gives a real eigenvalue that explicit methods must resolve too.
//   kTrapezoidal (default): per substep h, the spring-damper is implicit
//     (the trapezoidal rule on the linear part), the motor row (diagonal) is
//     eliminated in closed form, and what is left for the link is
//     (M + diag(S)) a = (forces) - C qd - g with S = G - G^2 / B' (G = h (h K_J / 4
//     + D_J / 2)): one forward dynamics of the link model (gtc's CRBA and
//     L^T D L, dynamics.hpp) with S added to the diagonal of M, at the midpoint predicted from the previous substep's acceleration. So a
//     substep costs one forward dynamics, a quarter of an RK4 step. A-stable for
//     any stiffness and damping, second order, and on the linear part it conserves
//     the spring-mass energy: no numerical damping of the spring modes. On the
//     arm (M(q) frozen per substep, the nonlinear terms extrapolated) the energy
//     error is O(h^2) and drifts slowly upward: 1.8e-7 of the total over 0.3 s of
//     free motion at the default step, 1.9e-5 over 3 s, where RK4 at the same step
//     loses 1.6e-5 in 0.3 s (the stiff mode's energy; tests/test_elastic.py).
//   kRK4: classical Runge-Kutta on (q, qd, theta, theta_d): 4 forward dynamics per
//     substep, stable only for h rho < 2.8 (rho = max(omega_max, the damping
//     rate)), and it damps the stiff mode numerically (|R(i h w)| = 1 - (h w)^6/144
//     per step). Kept for comparison.
// substeps = 0 chooses the substeps per inner period from omega_max
// (trapezoidal) or rho (RK4): the smallest count with h * that <= max_step_omega
// (default 1: the trapezoidal rule then shifts the stiffest mode's frequency by
// under 8 %, the arm's modes below 100 Hz by under 0.1 %). omega_max is the
// maximum over q = 0 and 64 seeded random configurations in the joint-limit box,
// times 1.1 (an estimate, not a bound).
// Measured on the CAD LWR under the paper's Exp. 1 gains (K = 10 H, 2 s, one tick
// of delay, sensor noise) against RK4 at 162 substeps per ms:
//   trapezoidal, h omega <= 4 / 2 / 1 / 0.5:  6 / 9 / 18 / 33 forward dynamics per ms,
//     max |q - q_ref| 2.7e-7 / 1.2e-7 / 3.1e-8 / 9.2e-9 rad (second order),
//     max |qd - qd_ref| 5.8e-4 / 2.5e-4 / 6.5e-5 / 2.1e-5 rad/s;
//   RK4, h omega <= 2 / 1:  36 / 72 forward dynamics per ms, 8.4e-9 / 3.9e-10 rad, 6.2e-5 / 4.8e-6 rad/s.
// (The tracking error itself is 3e-3 rad.) The trapezoidal rule at the default
// matches RK4's velocity accuracy at half its cost, keeps the spring modes'
// energy, and stays stable for any D_J; for the closed loop against its floor of
// one forward dynamics per substep see python benchmarks/elastic.py.
//
// Work: a control period costs inner_steps * substeps integrator steps (one
// forward dynamics each for the trapezoidal rule, four for RK4; about 1 us per
// forward dynamics on a 7-joint arm). The count is estimated at construction and
// a plant above kMaxStepsPerTick = 100000 steps per control period (about 0.1 s of
// computing per tick, minutes per simulated second) is refused, naming
// torque_rate, substeps or max_step_omega with the count it would need; the
// default LWR set takes 18.
//
// All options are validated at construction (std::invalid_argument naming
// the field); reset() and step() are noexcept and allocation-free; the noise
// comes from a seeded std::mt19937_64 (same seed, same run).
#pragma once

#include "gtc/plant.hpp"
#include "gtc/plant_interface.hpp"

#include <cstdint>
#include <random>

namespace gtc {

enum class PositionSensor : int {
  kMotor = 0,  // q~ = theta~ - tau_J~ / K_J (the LWR)
  kLink = 1,   // a link-side encoder
};

enum class TorqueDerivative : int {
  kFilteredDifference = 0,  // low-pass of the difference of sensor readings
  kTrue = 1,                // K_J (theta_d - qd) from the state
};

enum class ElasticIntegrator : int {
  kTrapezoidal = 0,  // implicit spring-damper, one CRBA + Cholesky per substep
  kRK4 = 1,          // explicit, 4 forward dynamics per substep
};

// the bound on the work of one control period: integrator steps (torque-loop
// periods per control period times substeps per torque-loop period), see above
constexpr long kMaxStepsPerTick = 100000;

struct ElasticOptions {
  // the joints
  Eigen::VectorXd stiffness;      // K_J (nv,) [Nm/rad], > 0
  Eigen::VectorXd damping;        // D_J (nv,) [Nms/rad], >= 0; empty: 0
  Eigen::VectorXd motor_inertia;  // B (nv,) [kg m^2], > 0 (reflected: N^2 J_m)
  Eigen::VectorXd motor_viscous;  // (nv,) [Nms/rad], motor side; empty: none
  Eigen::VectorXd motor_coulomb;  // (nv,) [Nm], motor side (tanh, PlantOptions::coulomb_velocity)
  // the torque loop
  Eigen::VectorXd shaped_inertia;  // B_theta (nv,) [kg m^2], > 0; empty: B
  Eigen::VectorXd torque_damping;  // D (nv,) [Nms/rad], >= 0; empty: 0
  double torque_rate = 3000.0;     // [Hz]; torque_rate * dt a whole number >= 1
  double torque_noise_std = 0.0;   // torque sensor [Nm]
  TorqueDerivative torque_derivative = TorqueDerivative::kFilteredDifference;
  double torque_derivative_cutoff = 500.0;  // [Hz]
  // what the outer controller measures
  PositionSensor position_sensor = PositionSensor::kMotor;
  long encoder_counts = 0;     // per revolution of the encoder's shaft; 0: exact
  Eigen::VectorXd gear_ratio;  // N (nv,) motor turns per joint turn (motor encoder); empty: 1
  // integration
  ElasticIntegrator integrator = ElasticIntegrator::kTrapezoidal;
  int substeps = 0;             // per inner period; 0: automatic
  double max_step_omega = 1.0;  // automatic substeps: h omega_max <= this
};

// the largest spring-mode frequency at q [rad/s]:
// sqrt(lambda_max(K^1/2 (M(q)^-1 + B^-1) K^1/2)); allocates (setup code)
double springModeFrequency(const Robot& robot, const VectorIn& q, const VectorIn& stiffness,
                           const VectorIn& motor_inertia);

class ElasticPlant : public PlantInterface {
 public:
  // PlantOptions: as for gtc::Plant except substeps and integrator, which
  // must stay at their defaults (ElasticOptions has its own)
  ElasticPlant(const Robot& robot, const PlantOptions& options, const ElasticOptions& elastic);

  // start at (q, qd) with the motor where the springs hold the link at zero
  // acceleration: tau_J = C(q, qd) qd + g(q), theta = q + K_J^-1 tau_J,
  // theta_d = qd
  Status reset(const VectorIn& q, const VectorIn& qd) noexcept override;
  // start from a full state (e.g. a deflected spring)
  Status resetElastic(const VectorIn& q, const VectorIn& qd, const VectorIn& theta,
                      const VectorIn& theta_d) noexcept;
  Status step(const VectorIn& tau_cmd, const VectorIn& tau_ext_joint) noexcept override;

  double time() const noexcept override { return t_; }
  double dt() const noexcept override { return options_.dt; }
  const Robot& robot() const noexcept override { return robot_; }
  const Eigen::VectorXd& q() const noexcept override { return q_; }
  const Eigen::VectorXd& qd() const noexcept override { return qd_; }
  const Eigen::VectorXd& measuredQ() const noexcept override;
  const Eigen::VectorXd& measuredQd() const noexcept override;
  const Eigen::VectorXd& tauApplied() const noexcept override { return tau_applied_; }
  const Eigen::VectorXd& tauExt() const noexcept override { return tau_ext_; }
  bool saturated() const noexcept override { return saturated_; }
  const Eigen::VectorXi& saturatedTicks() const noexcept override { return saturated_ticks_; }
  const ElasticState* elastic() const noexcept override { return &state_; }

  const Eigen::VectorXd& theta() const noexcept { return th_; }
  const Eigen::VectorXd& thetaD() const noexcept { return thd_; }
  const Eigen::VectorXd& measuredTorque() const noexcept { return tau_meas_; }  // tau_J~
  int innerSteps() const noexcept { return inner_steps_; }  // torque-loop periods per dt
  int substeps() const noexcept { return substeps_; }       // integrator steps per inner period
  double omegaMax() const noexcept { return omega_max_; }   // [rad/s], see the header
  const PlantOptions& options() const noexcept { return options_; }
  const ElasticOptions& elasticOptions() const noexcept { return elastic_; }

 private:
  void externalTorque(double t, Eigen::VectorXd& out) noexcept;  // joint input + pushes
  void trapezoidal(double h) noexcept;
  void rk4(double h) noexcept;
  void derivative(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& th,
                  const Eigen::VectorXd& w, Eigen::VectorXd& a, Eigen::VectorXd& wd) noexcept;
  void readTorque() noexcept;       // the torque sensor
  void sense() noexcept;            // the sensors at the end of an inner period
  void measurePosition() noexcept;  // the outer controller's position reading
  void measure() noexcept;          // the outer controller's measurement
  void updateState() noexcept;
  double quantize(double x, int i) const noexcept;

  const Robot& robot_;
  PlantOptions options_;
  ElasticOptions elastic_;
  Workspace ws_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  int n_ = 0, inner_steps_ = 1, substeps_ = 1;
  double h_inner_ = 0.0, h_ = 0.0, omega_max_ = 0.0, tau_dot_gain_ = 0.0;
  double t_ = 0.0;
  // parameters, (nv,)
  Eigen::VectorXd K_, D_, B_, r_, Dt_, mv_, mc_, lv_, lc_, quantum_;
  // trapezoidal constants for the step h_: G, B + h mv / 2 + G, and S, added to
  // the diagonal of the link's M(q)
  Eigen::VectorXd G_, Bm_, Sdiag_;
  // state and inputs
  Eigen::VectorXd q_, qd_, th_, thd_, u_, ext_, hold_ext_, tau_m_, tau_m_sum_, tau_applied_,
      tau_ext_;
  // scratch
  Eigen::VectorXd b_, a_prev_, wa_prev_, rw_, vn_, wn_, qs_, vs_, ths_, ws2_, tmp_, f_;
  Eigen::VectorXd k1q_, k1v_, k1t_, k1w_, k2q_, k2v_, k2t_, k2w_, k3q_, k3v_, k3t_, k3w_, k4q_,
      k4v_, k4t_, k4w_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_;
  // sensors and measurement
  Eigen::VectorXd tau_meas_, tau_meas_prev_, tau_dot_, q_meas_;
  JointSensor sensor_;
  bool saturated_ = false;
  Eigen::VectorXi saturated_ticks_;
  ElasticState state_;
};

}  // namespace gtc
