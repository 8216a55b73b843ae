// gtc::ElasticPlant: option checks that name the field, the torque-loop rate
// check, the automatic substeps, and a single elastic joint against the
// closed-form two-mass-spring response.
#include "gtc/controller.hpp"
#include "gtc/elastic_plant.hpp"
#include "gtc/rollout.hpp"
#include "test_arms.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

namespace {

using Eigen::VectorXd;

// one link about the vertical axis (no gravity torque): inertia about the
// axis izz + m (cx^2 + cy^2) = 0.02 + 2 (0.1^2) = 0.04 kg m^2
const char* kOneLink = R"(<?xml version="1.0"?>
<robot name="one_link">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0 0.05"/><mass value="2.0"/>
    <inertia ixx="0.011" iyy="0.011" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
</robot>)";
constexpr double kLinkInertia = 0.04;

gtc::ElasticOptions options(int n) {
  gtc::ElasticOptions e;
  e.stiffness = VectorXd::Constant(n, 1e4);
  e.motor_inertia = VectorXd::Constant(n, 0.5);
  return e;
}

void expectError(const std::function<void()>& f, const std::string& start) {
  try {
    f();
    ADD_FAILURE() << "no error, expected one starting with '" << start << "'";
  } catch (const std::invalid_argument& err) {
    EXPECT_EQ(std::string(err.what()).rfind(start, 0), 0u) << err.what();
  }
}

TEST(ElasticPlant, RefusesBadOptionsNamingTheField) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = robot.nv();
  gtc::PlantOptions po;
  auto build = [&](gtc::ElasticOptions e, gtc::PlantOptions p) {
    return [=, &robot] { gtc::ElasticPlant plant(robot, p, e); };
  };
  gtc::ElasticOptions e = options(n);
  e.stiffness = VectorXd::Constant(n - 1, 1e4);
  expectError(build(e, po), "stiffness: expected shape (7,), got (6,)");
  e = options(n);
  e.stiffness[2] = -1.0;
  expectError(build(e, po), "stiffness[2]: expected a finite value > 0, got -1");
  e = options(n);
  e.motor_inertia = VectorXd();
  expectError(build(e, po), "motor_inertia: required");
  e = options(n);
  e.damping = VectorXd::Constant(n, -0.1);
  expectError(build(e, po), "damping[0]: expected a finite value >= 0");
  e = options(n);
  e.torque_rate = 2500.0;  // 2.5 inner periods per millisecond
  expectError(build(e, po), "torque_rate: expected a rate whose period divides the control period");
  e = options(n);
  e.torque_rate = 500.0;  // slower than the control loop
  expectError(build(e, po), "torque_rate:");
  e = options(n);
  e.encoder_counts = -4;
  expectError(build(e, po), "encoder_counts: expected a whole number >= 0");
  e = options(n);
  e.max_step_omega = 0.0;
  expectError(build(e, po), "max_step_omega: expected a finite value > 0");
  gtc::PlantOptions p2 = po;
  p2.substeps = 4;
  expectError(build(options(n), p2), "substeps: the elastic plant chooses its own");
  p2 = po;
  p2.delay_ticks = -1;  // the rigid plant's checks apply too
  expectError(build(options(n), p2), "delay_ticks: expected >= 0");
}

TEST(ElasticPlant, InnerRateAndAutomaticSubsteps) {
  const gtc::Robot robot = gtc::Robot::fromUrdfString(kOneLink);
  gtc::PlantOptions po;
  gtc::ElasticOptions e = options(1);
  gtc::ElasticPlant plant(robot, po, e);
  EXPECT_EQ(plant.innerSteps(), 3);  // 3 kHz under 1 kHz
  // omega^2 = K (1 / I + 1 / B), one joint: the estimate is 1.1 times it
  const double w = std::sqrt(1e4 * (1.0 / kLinkInertia + 1.0 / 0.5));
  EXPECT_NEAR(plant.omegaMax(), 1.1 * w, 1e-9 * w);
  EXPECT_NEAR(gtc::springModeFrequency(robot, VectorXd::Zero(1), e.stiffness, e.motor_inertia), w,
              1e-9 * w);
  // the smallest count with h omega_max <= 1
  const int expected = static_cast<int>(std::ceil(1e-3 / 3 * 1.1 * w));
  EXPECT_EQ(plant.substeps(), expected);
  e.torque_rate = 8000.0;
  e.substeps = 2;
  gtc::ElasticPlant fast(robot, po, e);
  EXPECT_EQ(fast.innerSteps(), 8);
  EXPECT_EQ(fast.substeps(), 2);
}

TEST(ElasticPlant, WorkPerTickIsCountedBeforeAnyCastAndBounded) {
  const gtc::Robot robot = gtc::Robot::fromUrdfString(kOneLink);
  gtc::PlantOptions po;
  gtc::ElasticOptions e = options(1);
  // a count far above INT_MAX used to be cast to int (undefined behaviour)
  e.max_step_omega = 1e-12;
  expectError([&] { gtc::ElasticPlant p(robot, po, e); }, "max_step_omega: 1e-12 (h rho <= 1e-12 with omega_max = ");
  e = options(1);
  e.torque_rate = 1e9;
  expectError([&] { gtc::ElasticPlant p(robot, po, e); },
              "torque_rate: 1000000000 Hz is 1000000 torque-loop periods per control period dt = 0.001 s");
  e = options(1);
  e.substeps = 40000;  // times 3 torque-loop periods
  expectError([&] { gtc::ElasticPlant p(robot, po, e); }, "substeps: 40000 substeps per torque-loop period, times 3");
  e.substeps = static_cast<int>(gtc::kMaxStepsPerTick / 3);
  gtc::ElasticPlant at_bound(robot, po, e);
  EXPECT_EQ(at_bound.substeps() * at_bound.innerSteps(), 99999);
  // a refused rate is shown as given, not rounded to six digits
  e = options(1);
  e.torque_rate = 999.9999;
  expectError([&] { gtc::ElasticPlant p(robot, po, e); }, "torque_rate: expected a rate whose period divides");
  try {
    gtc::ElasticPlant p(robot, po, e);
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("got 999.9999 Hz (torque_rate * dt = 0.9999999"), std::string::npos)
        << err.what();
  }
}

// two inertias I (link) and B (motor) on a spring-damper, no torque loop
// (B_theta = B, D = 0: tau_m = u = 0): the relative angle d = theta - q obeys
// d'' + 2 z w d' + w^2 d = 0 with w^2 = K (1/I + 1/B), 2 z w = D_J (1/I + 1/B),
// and I q + B theta keeps its initial value. Returns the largest deviation
// from that closed form over 0.1 s.
double twoMassError(int integrator, double D, double max_step_omega) {
  const gtc::Robot robot = gtc::Robot::fromUrdfString(kOneLink);
  gtc::PlantOptions po;
  gtc::ElasticOptions e = options(1);
  e.damping = VectorXd::Constant(1, D);
  e.integrator = static_cast<gtc::ElasticIntegrator>(integrator);
  e.max_step_omega = max_step_omega;
  gtc::ElasticPlant plant(robot, po, e);
  const double I = kLinkInertia, B = 0.5, K = 1e4, d0 = 1e-2;
  const double s = 1.0 / I + 1.0 / B, w = std::sqrt(K * s), zw = 0.5 * D * s;
  const double wd = std::sqrt(w * w - zw * zw);
  const VectorXd zero = VectorXd::Zero(1);
  EXPECT_EQ(plant.resetElastic(zero, zero, VectorXd::Constant(1, d0), zero), gtc::Status::kOk);
  const double c = B * d0 / (I + B);  // I q + B theta = B d0, at rest
  double worst = 0.0;
  for (int k = 1; k <= 100; ++k) {
    EXPECT_EQ(plant.step(zero, zero), gtc::Status::kOk);
    const double t = k * 1e-3;
    const double d = d0 * std::exp(-zw * t) * (std::cos(wd * t) + zw / wd * std::sin(wd * t));
    const double q = c - B / (I + B) * d, theta = c + I / (I + B) * d;
    worst = std::max({worst, std::abs(plant.q()[0] - q), std::abs(plant.theta()[0] - theta)});
  }
  return worst / d0;
}

TEST(ElasticPlant, SingleJointMatchesTwoMassSpring) {
  for (double D : {0.0, 2.0}) {
    // the trapezoidal rule: second order (its phase error is w t (h w)^2 / 12)
    const double coarse = twoMassError(0, D, 0.02), fine = twoMassError(0, D, 0.01);
    EXPECT_LT(fine, 1e-3) << "D_J " << D;
    EXPECT_GT(coarse / fine, 3.0) << "D_J " << D;
    EXPECT_LT(coarse / fine, 5.0) << "D_J " << D;
    // RK4: fourth order, far more accurate at the same step
    EXPECT_LT(twoMassError(1, D, 0.05), 1e-5) << "D_J " << D;
  }
}

TEST(ElasticPlant, RolloutLogsTheMotorSide) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = robot.nv();
  gtc::PlantOptions po;
  gtc::ElasticOptions e = options(n);
  e.shaped_inertia = VectorXd::Constant(n, 0.1);
  e.torque_damping = VectorXd::Constant(n, 20.0);
  gtc::ElasticPlant plant(robot, po, e);
  gtc::Gains gains{VectorXd::Constant(n, 100.0), VectorXd::Constant(n, 10.0),
                   gtc::Damping::diag(VectorXd::Constant(n, 5.0))};
  gtc::TrackingController ctrl(robot, gains);
  const int T = 200;
  gtc::RowMatrix qr = gtc::RowMatrix::Constant(T, n, 0.2), zero = gtc::RowMatrix::Zero(T, n);
  gtc::RolloutLog log(T, n, true), rigid_log(T, n);
  plant.reset(qr.row(0).transpose(), VectorXd::Zero(n));
  gtc::RolloutOptions ro;
  ASSERT_EQ(gtc::rollout(plant, ctrl, nullptr, qr, zero, zero, zero, ro, log), gtc::Status::kOk);
  ASSERT_EQ(log.failure, gtc::Failure::kNone);
  // tau_J logged at a tick is K (theta - q) + D (theta_d - qd) of that tick's state
  for (int k = 0; k < T; k += 37)
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(log.tau_J(k, i),
                  1e4 * (log.theta(k, i) - log.q(k, i)) + 0.0 * (log.theta_d(k, i) - log.qd(k, i)),
                  1e-9 * (1.0 + std::abs(log.tau_J(k, i))));
  // holding still, the mean motor torque carries the joint torque (the motor does not accelerate)
  for (int i = 0; i < n; ++i) EXPECT_NEAR(log.tau_m(T - 1, i), log.tau_J(T - 1, i), 0.05);
  // a rigid plant leaves the motor-side logs empty
  gtc::Plant rigid(robot, po);
  rigid.reset(qr.row(0).transpose(), VectorXd::Zero(n));
  EXPECT_EQ(rigid.elastic(), nullptr);
  ASSERT_EQ(gtc::rollout(rigid, ctrl, nullptr, qr, zero, zero, zero, ro, rigid_log), gtc::Status::kOk);
  EXPECT_EQ(rigid_log.theta.rows(), 0);
}

}  // namespace
