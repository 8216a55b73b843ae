// The passivity regressor against Pinocchio's RNEA regressor (polarized) and
// our passivity pass; the adaptive controller's real-time properties. Its own
// executable: it counts allocations with alloc_counter.hpp.
#include "gtc/adaptive.hpp"
#include "gtc/dynamics.hpp"
#include "gtc/regressor.hpp"
#include "lwr4plus_urdf.hpp"
#include "test_arms.hpp"

#include <pinocchio/algorithm/regressor.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>

#include <gtest/gtest.h>

#include <cstdlib>
#include <functional>
#include <random>

#include "alloc_counter.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using gtc_test::expectThrowContaining;
using gtc_test::randomVector;
using gtc_test::relativeError;
using gtc_test::trials;

gtc::Robot pandaWithArmature() {
  gtc::RobotOptions o;
  o.locked_joints = {"panda_finger_joint1", "panda_finger_joint2"};
  o.armature = VectorXd::LinSpaced(7, 0.05, 0.2);
  return gtc::Robot::fromUrdfFile(gtc_test::robotsDir() + "/panda_description/urdf/panda.urdf", o);
}

gtc::Robot lwrWithArmature() {
  gtc::RobotOptions o;
  o.armature = VectorXd::LinSpaced(7, 0.05, 0.005);
  return gtc::Robot::fromUrdfString(gtc_test::kLwr4plusCadUrdf, o);
}

TEST(Regressor, TheTreePassProductsEqualTheExplicitRegressorProducts) {
  // passivityRegressorProducts runs on gtc's recursive passes (tree frames, the
  // body blocks of Y^T s written out per body); passivityRegressor forms Y with
  // Pinocchio's joint visitors and A_b: the two must agree, on the LWR (three joints
  // about -y or y: tree frames rotated against Pinocchio's), the Panda and the
  // branched tree (unaligned axes, a prismatic joint), for estimates far from the model
  std::mt19937 gen{34};
  for (const gtc::Robot& robot : {lwrWithArmature(), pandaWithArmature(), gtc_test::branchedTree()}) {
    const int n = robot.nv(), N = gtc::numBodies(robot);
    gtc::RegressorColumns cols;
    cols.armature = true;
    const int p = cols.count(robot);
    gtc::RegressorWorkspace rws(robot);
    MatrixXd Y(n, p);
    VectorXd tau(n), yts(p);
    const VectorXd model = gtc::inertialParameters(robot, cols);
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomVector(gen, n, 2.0), qd = randomVector(gen, n, 2.0),
                     vr = randomVector(gen, n, 2.0), ar = randomVector(gen, n, 5.0),
                     s = randomVector(gen, n, 1.0);
      // every parameter perturbed (the body columns each matter): the model scaled per entry, plus noise
      const VectorXd theta = model.cwiseProduct(VectorXd::Ones(p) + randomVector(gen, p, 0.5)) +
                             randomVector(gen, p, 0.1);
      ASSERT_EQ(gtc::passivityRegressor(robot, rws, q, qd, vr, ar, Y, cols), gtc::Status::kOk);
      ASSERT_EQ(gtc::passivityRegressorProducts(robot, rws, q, qd, vr, ar, theta, s, tau, yts, cols),
                gtc::Status::kOk);
      const VectorXd yts_ref = Y.transpose() * s;
      EXPECT_LT(relativeError(tau, Y * theta), 1e-12) << robot.name();
      EXPECT_LT(relativeError(yts, yts_ref), 1e-12) << robot.name();
      // per body, against that body's own block (a small block is not hidden by a large one)
      for (int b = 0; b < N; ++b)
        EXPECT_LT((yts.segment<10>(10 * b) - yts_ref.segment<10>(10 * b)).norm(),
                  1e-12 * (1.0 + yts_ref.segment<10>(10 * b).norm()))
            << robot.name() << " body " << b;
    }
  }
}

TEST(Regressor, TimesTheModelParametersIsThePassivityTorque) {
  std::mt19937 gen{31};
  std::vector<gtc::Robot> arms = gtc_test::allArms();
  arms.push_back(pandaWithArmature());
  for (const gtc::Robot& robot : arms) {
    const int n = robot.nv();
    gtc::RegressorColumns cols;
    cols.armature = robot.armature().cwiseAbs().sum() > 0;
    gtc::RegressorWorkspace rws(robot);
    gtc::Workspace ws(robot);
    const VectorXd theta = gtc::inertialParameters(robot, cols);
    ASSERT_EQ(theta.size(), cols.count(robot));
    MatrixXd Y(n, cols.count(robot));
    VectorXd tau(n);
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomVector(gen, n, 1.5), qd = randomVector(gen, n, 2.0),
                     vr = randomVector(gen, n, 2.0), ar = randomVector(gen, n, 5.0);
      ASSERT_EQ(gtc::passivityRegressor(robot, rws, q, qd, vr, ar, Y, cols), gtc::Status::kOk);
      ASSERT_EQ(gtc::passivityTorque(robot, ws, q, qd, vr, ar, tau), gtc::Status::kOk);
      EXPECT_LT(relativeError(Y * theta, tau), 1e-12) << robot.name();
    }
  }
}

TEST(Regressor, EqualsThePolarizedRneaRegressorOfPinocchio) {
  // Y_SL(q, qd, qd_r, qdd_r) = Y(q, (qd + qd_r)/2, qdd_r) - Y(q, (qd - qd_r)/2, 0) + Y(q, 0, 0)
  std::mt19937 gen{32};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    pinocchio::Data ref(robot.model());
    gtc::RegressorWorkspace rws(robot);
    const VectorXd z = VectorXd::Zero(n);
    MatrixXd Y(n, 10 * gtc::numBodies(robot));
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomVector(gen, n, 1.5), qd = randomVector(gen, n, 2.0),
                     vr = randomVector(gen, n, 2.0), ar = randomVector(gen, n, 5.0);
      MatrixXd expected = pinocchio::computeJointTorqueRegressor(robot.model(), ref, q, (qd + vr) / 2, ar);
      expected -= pinocchio::computeJointTorqueRegressor(robot.model(), ref, q, (qd - vr) / 2, z);
      expected += pinocchio::computeJointTorqueRegressor(robot.model(), ref, q, z, z);
      ASSERT_EQ(gtc::passivityRegressor(robot, rws, q, qd, vr, ar, Y), gtc::Status::kOk);
      EXPECT_LT(relativeError(Y, expected), 1e-12) << robot.name();
      // the velocity terms are there (not a trivial match)
      EXPECT_GT((expected - pinocchio::computeJointTorqueRegressor(robot.model(), ref, q, z, ar)).norm(), 1e-3);
    }
  }
}

TEST(Regressor, ProductsEqualTheMatrixProducts) {
  std::mt19937 gen{33};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    gtc::RegressorColumns cols;
    cols.armature = true;
    cols.friction = true;
    cols.coulomb_velocity = 0.3;
    const int p = cols.count(robot);
    gtc::RegressorWorkspace rws(robot);
    MatrixXd Y(n, p);
    VectorXd tau(n), yts(p);
    for (int t = 0; t < 10; ++t) {
      const VectorXd q = randomVector(gen, n, 1.5), qd = randomVector(gen, n, 2.0),
                     vr = randomVector(gen, n, 2.0), ar = randomVector(gen, n, 5.0),
                     s = randomVector(gen, n, 1.0), theta = randomVector(gen, p, 1.0);
      ASSERT_EQ(gtc::passivityRegressor(robot, rws, q, qd, vr, ar, Y, cols), gtc::Status::kOk);
      ASSERT_EQ(gtc::passivityRegressorProducts(robot, rws, q, qd, vr, ar, theta, s, tau, yts, cols),
                gtc::Status::kOk);
      EXPECT_LT(relativeError(tau, Y * theta), 1e-12) << robot.name();
      EXPECT_LT(relativeError(yts, Y.transpose() * s), 1e-12) << robot.name();
      // the friction columns as documented
      EXPECT_NEAR(Y(1, 10 * gtc::numBodies(robot) + n + 1), vr[1], 1e-15);
      EXPECT_NEAR(Y(1, 10 * gtc::numBodies(robot) + 2 * n + 1), std::tanh(vr[1] / 0.3), 1e-15);
    }
  }
}

TEST(Regressor, PseudoInertiaRoundTripsAndIsPositiveForARealBody) {
  const gtc::Robot robot = gtc_test::panda();  // a physically consistent model
  const VectorXd theta = gtc::inertialParameters(robot);
  for (int b = 0; b < gtc::numBodies(robot); ++b) {
    const Eigen::Matrix<double, 10, 1> pi = theta.segment<10>(10 * b);
    const Eigen::Matrix4d P = gtc::pseudoInertia(pi);
    EXPECT_LT((gtc::parametersOfPseudoInertia(P) - pi).norm(), 1e-15);
    // against Pinocchio's own
    const Eigen::Matrix4d Pp = robot.model().inertias[b + 1].toPseudoInertia().toMatrix();
    EXPECT_LT((P - Pp).norm(), 1e-14);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(P).eigenvalues()[0], 0.0);
  }
}

// noexcept is part of a function's type: check the functions, not a call
// expression (argument conversions are not theirs)
template <typename R, typename... A>
constexpr bool isNoexcept(R (*)(A...) noexcept) { return true; }
template <typename R, typename... A>
constexpr bool isNoexcept(R (*)(A...)) { return false; }
template <typename C, typename R, typename... A>
constexpr bool isNoexcept(R (C::*)(A...) noexcept) { return true; }
template <typename C, typename R, typename... A>
constexpr bool isNoexcept(R (C::*)(A...)) { return false; }

gtc::Gains gtcGains(int n) {
  return {VectorXd::Constant(n, 200.0), VectorXd::Constant(n, 20.0),
          gtc::Damping::diag(VectorXd::Constant(n, 10.0))};
}

TEST(Adaptive, TicksAllocateNothingAndAreNoexcept) {
  static_assert(isNoexcept(&gtc::AdaptiveController::torque));
  static_assert(isNoexcept(&gtc::AdaptiveController::parameterRate));
  static_assert(isNoexcept(&gtc::passivityRegressor));
  static_assert(isNoexcept(&gtc::passivityRegressorProducts));
  static_assert(!isNoexcept(&gtc::checked::passivityRegressor));
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv(), N = gtc::numBodies(robot);
    gtc::RegressorColumns cols;
    cols.armature = cols.friction = true;
    const int p_all = cols.count(robot);
    gtc::RegressorWorkspace rws(robot);
    MatrixXd Y(n, p_all);
    VectorXd theta = gtc::inertialParameters(robot, cols), yts(p_all), tau(n);

    // a gradient law with a full Gamma, bounds with a diagonal one, a natural law with
    // leakage, dead zone and friction columns
    gtc::AdaptationOptions grad;
    grad.Gamma = MatrixXd::Identity(10 * N, 10 * N) * 0.1 + MatrixXd::Constant(10 * N, 10 * N, 0.001);
    gtc::AdaptationOptions box;
    box.Gamma = MatrixXd::Identity(10 * N, 10 * N);
    box.lower = VectorXd::Constant(10 * N, -50.0);
    box.upper = VectorXd::Constant(10 * N, 50.0);
    gtc::AdaptationOptions nat;
    nat.law = gtc::AdaptationLaw::kNatural;
    nat.gamma = VectorXd::Constant(1, 1e3);  // slow enough that the forcing below stays bounded
    nat.sigma = 0.1;
    nat.dead_zone = 1e-3;
    nat.friction = true;
    VectorXd theta0 = gtc::inertialParameters(robot, cols);
    theta0.tail(2 * n).setConstant(0.2);  // friction estimates start > 0
    theta0.head(10 * N) = gtc::nearestPhysical(theta0.head(10 * N), 1e-5);  // inside the cone
    gtc::AdaptiveController a(robot, gtcGains(n), grad), b(robot, gtcGains(n), box),
        c(robot, gtcGains(n), nat, theta0);
    VectorXd q = VectorXd::Constant(n, 0.1), qd = VectorXd::Constant(n, 0.2), z = VectorXd::Zero(n);
    const VectorXd q_des = VectorXd::Constant(n, 0.05), qd_des = VectorXd::Constant(n, -0.1);
    VectorXd rate_a(a.parameters().size()), rate_c(c.parameters().size());
    int bad = 0;
    auto tick = [&](int k) {
      q[k % n] += 1e-4;
      bad += gtc::passivityRegressor(robot, rws, q, qd, qd_des, z, Y, cols) != gtc::Status::kOk;
      bad += gtc::passivityRegressorProducts(robot, rws, q, qd, qd_des, z, theta, qd, tau, yts, cols) !=
             gtc::Status::kOk;
      bad += a.torque(q, qd, q_des, qd_des, z, tau) != gtc::Status::kOk;
      bad += b.torque(q, qd, q_des, qd_des, z, tau) != gtc::Status::kOk;
      bad += c.torque(q, qd, q_des, qd_des, z, tau) != gtc::Status::kOk;
      bad += a.parameterRate(q, qd, q_des, qd_des, z, rate_a) != gtc::Status::kOk;
      bad += c.parameterRate(q, qd, q_des, qd_des, z, rate_c) != gtc::Status::kOk;
    };
    tick(0);
    long allocations = 0;
    {
      gtc_alloc::Guard guard;
      for (int k = 0; k < 10000; ++k) tick(k);
      // the error path: non-finite input, the estimate's gravity torque
      q[0] = std::nan("");
      bad += c.torque(z, q, q_des, qd_des, z, tau) != gtc::Status::kNonFinite;
      q[0] = 0.1;
      allocations = guard.count();
    }
    EXPECT_EQ(bad, 0) << robot.name();
    EXPECT_EQ(allocations, 0) << robot.name();
    EXPECT_EQ(c.frozenSteps(), 0) << robot.name();
    EXPECT_TRUE(a.parameters().allFinite() && c.parameters().allFinite());
  }
}

TEST(Adaptive, NonFiniteInputGivesTheGravityOfTheEstimate) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = robot.nv(), N = gtc::numBodies(robot);
  gtc::AdaptationOptions o;
  o.Gamma = MatrixXd::Identity(10 * N, 10 * N);
  gtc::AdaptiveController ctrl(robot, gtcGains(n), o);
  gtc::Workspace ws(robot);
  VectorXd q = VectorXd::Constant(n, 0.3), z = VectorXd::Zero(n), tau(n), g(n), bad = z;
  bad[2] = std::nan("");
  const VectorXd before = ctrl.parameters();
  EXPECT_EQ(ctrl.torque(q, bad, z, z, z, tau), gtc::Status::kNonFinite);
  gtc::gravity(robot, ws, q, g);  // the estimate is still the model's own
  EXPECT_LT((tau - g).norm(), 1e-12);
  EXPECT_EQ(ctrl.parameters(), before);  // no adaptation
  EXPECT_EQ(ctrl.torque(bad, z, z, z, z, tau), gtc::Status::kNonFinite);
  EXPECT_EQ(tau, VectorXd::Zero(n));
}

TEST(Adaptive, AnEmptyAdaptedSetIsRefusedNotEveryBody) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = 7, N = 7;
  gtc::AdaptationOptions o;
  o.Gamma = MatrixXd::Identity(10 * N, 10 * N);
  gtc::AdaptiveController all(robot, gtcGains(n), o);  // not set: every body
  EXPECT_EQ(static_cast<int>(all.adapted().size()), 10 * N);
  o.adapted.emplace();  // set and empty: nothing would adapt
  o.Gamma.resize(0, 0);
  expectThrowContaining([&] { gtc::AdaptiveController(robot, gtcGains(n), o); }, "adapted: empty, nothing would adapt");
}

TEST(Regressor, NearestPhysicalRefusesAFloorBeyondTheBodysSize) {
  const gtc::Robot robot = gtc_test::panda();
  const int N = gtc::numBodies(robot);
  gtc::RegressorColumns cols;
  const VectorXd pi = gtc::inertialParameters(robot, cols).head(10 * N);
  // 1e6 kg m^2 would spread a body's mass kilometres from its centre of mass
  expectThrowContaining([&] { gtc::nearestPhysical(pi, 1e6); }, "min_eigenvalue: 1000000 kg m^2 would spread body 0");
  expectThrowContaining([&] { gtc::nearestPhysical(pi, 1e-4, 0.0); }, "max_radius: expected a finite value > 0 [m]");
  // a small floor is a small change, and a floor every body is above changes nothing
  const VectorXd fixed = gtc::nearestPhysical(pi, 1e-5);
  EXPECT_LT((fixed - pi).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(gtc::nearestPhysical(fixed, 1e-9), fixed);
}

TEST(Adaptive, AnOverflowingTorqueIsANonFiniteResultAndNoStep) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = 7, N = 7;
  gtc::AdaptationOptions o;
  o.Gamma = MatrixXd::Identity(10 * N, 10 * N);
  gtc::RegressorColumns cols;
  cols.armature = true;
  VectorXd theta0 = gtc::inertialParameters(robot, cols);
  theta0[10 * N] = 1e308;  // armature of joint 1: finite, but its qdd_ref = -20 qd_err times it overflows
  gtc::AdaptiveController c(robot, gtcGains(n), o, theta0);
  const VectorXd q = VectorXd::Constant(n, 0.3), qd = VectorXd::Constant(n, 1.0), z = VectorXd::Zero(n);
  VectorXd tau(n);
  EXPECT_EQ(c.torque(q, qd, z, z, z, tau), gtc::Status::kNonFiniteResult);
  EXPECT_EQ(tau, VectorXd::Zero(n));
  EXPECT_EQ(c.parameters(), theta0);  // no step
  EXPECT_EQ(c.adaptationSteps(), 0);
}

TEST(Adaptive, TheLeakIsItsExactFlowForAnySigmaDt) {
  // in the dead zone only the leak acts: theta_hat - theta0 -> exp(-sigma dt) (theta_hat - theta0),
  // also at sigma dt = 5 (explicit Euler: times -4); the counters count the steps tried
  const gtc::Robot robot = gtc_test::panda();
  const int n = 7, N = 7;
  gtc::RegressorColumns cols;
  cols.armature = true;
  VectorXd theta0 = gtc::inertialParameters(robot, cols);
  theta0.head(10 * N) = gtc::nearestPhysical(theta0.head(10 * N), 1e-5);  // inside the cone
  VectorXd shifted = theta0;
  shifted.segment(60, 10) *= 1.5;  // P scaled: still physical
  gtc::AdaptationOptions grad, nat;
  grad.Gamma = MatrixXd::Identity(10 * N, 10 * N);
  nat.law = gtc::AdaptationLaw::kNatural;
  nat.gamma = VectorXd::Constant(1, 1.0);
  for (gtc::AdaptationOptions* o : {&grad, &nat}) {
    o->sigma = 5000.0;
    o->dead_zone = 1e3;
    gtc::AdaptiveController c(robot, gtcGains(n), *o, theta0);
    ASSERT_EQ(c.setParameters(shifted), gtc::Status::kOk);
    const VectorXd q = VectorXd::Constant(n, 0.1), qd = VectorXd::Constant(n, 0.2), z = VectorXd::Zero(n);
    VectorXd tau(n);
    for (int k = 1; k <= 3; ++k) {
      ASSERT_EQ(c.torque(q, qd, z, z, z, tau), gtc::Status::kOk);
      const VectorXd expected = std::exp(-5.0 * k) * (shifted - theta0);
      EXPECT_LT((c.parameters() - theta0 - expected).cwiseAbs().maxCoeff(), 1e-12 * shifted.cwiseAbs().maxCoeff());
    }
    EXPECT_EQ(c.adaptationSteps(), o->law == gtc::AdaptationLaw::kNatural ? 3 * N : 3);
    EXPECT_EQ(c.frozenSteps(), 0);
    c.reset();
    EXPECT_EQ(c.adaptationSteps(), 0);
  }
}

TEST(Adaptive, RefusalsNameTheParameter) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = 7, N = 7;
  gtc::AdaptationOptions o;
  o.Gamma = -MatrixXd::Identity(10 * N, 10 * N);
  expectThrowContaining([&] { gtc::AdaptiveController(robot, gtcGains(n), o); },
                        "Gamma: expected a positive definite matrix, got the smallest eigenvalue -1");
  gtc::AdaptationOptions nat;
  nat.law = gtc::AdaptationLaw::kNatural;
  nat.gamma = VectorXd::Constant(1, 1.0);
  VectorXd theta0 = gtc::inertialParameters(robot, {true, false, 0.01});
  theta0[10] = -1.0;  // body 1 with a negative mass
  expectThrowContaining([&] { gtc::AdaptiveController(robot, gtcGains(n), nat, theta0); },
                        "theta0: body 1 (theta0[10:20]) is not physically consistent");
  gtc::Gains scaled = gtcGains(n);
  scaled.H = gtc::Damping::inertiaScaled(10.0);
  expectThrowContaining([&] { gtc::AdaptiveController(robot, scaled, nat); },
                        "H: expected a diagonal or full matrix, got InertiaScaled");
}

}  // namespace

namespace {

// the textbook exponential map of one body, as the natural law defines it:
// P+ = P^1/2 expm(-dt/gamma P^1/2 G P^1/2) P^1/2 (the square root from the
// symmetric eigendecomposition, expm Eigen's Pade approximant), with G the
// symmetric 4x4 of <G, P(dpi)> = y^T dpi for every dpi, solved for from that
// definition (10 equations, one per parameter); theta: ||dt/(2 gamma) P G||_1, the
// norm gtc's expm scales by (B = expm(-dt/(2 gamma) P G), P+ = B P B^T)
Eigen::Matrix4d referenceExponentialMap(const Eigen::Matrix4d& P, const Eigen::Matrix<double, 10, 1>& y,
                                        double dt, double gamma, double& theta) {
  // G's 10 free entries, in the order (00, 01, 11, 02, 12, 22, 03, 13, 23, 33)
  const int rows[10] = {0, 0, 1, 0, 1, 2, 0, 1, 2, 3}, cols[10] = {0, 1, 1, 2, 2, 2, 3, 3, 3, 3};
  auto unit = [&](int e) {
    Eigen::Matrix4d E = Eigen::Matrix4d::Zero();
    E(rows[e], cols[e]) = E(cols[e], rows[e]) = 1.0;
    return E;
  };
  Eigen::Matrix<double, 10, 10> M;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Matrix4d Pi = gtc::pseudoInertia(Eigen::Matrix<double, 10, 1>::Unit(i));
    for (int e = 0; e < 10; ++e) M(i, e) = (unit(e) * Pi).trace();
  }
  const Eigen::Matrix<double, 10, 1> g = M.fullPivLu().solve(y);
  Eigen::Matrix4d G = Eigen::Matrix4d::Zero();
  for (int e = 0; e < 10; ++e) G += g[e] * unit(e);
  theta = (0.5 * dt / gamma * P * G).cwiseAbs().colwise().sum().maxCoeff();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(P);
  const Eigen::Matrix4d R = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().asDiagonal() *
                            eig.eigenvectors().transpose();
  const Eigen::Matrix4d X = (-dt / gamma) * R * G * R;
  return R * X.exp() * R;
}

}  // namespace

TEST(Adaptive, TheNaturalStepIsTheExponentialMapOfTheReference) {
  // one tick of the natural law against referenceExponentialMap per body, from Y^T s
  // of the explicit regressor: gains from slow steps (a low degree of expm's series,
  // P moving by 1e-8 of itself) to steps that need the scaling and squaring (P growing
  // a hundredfold), on random states of the LWR and the Panda
  std::mt19937 gen{35};
  for (const gtc::Robot& robot : {lwrWithArmature(), pandaWithArmature()}) {
    const int n = robot.nv(), N = gtc::numBodies(robot);
    gtc::RegressorColumns cols;
    cols.armature = true;
    VectorXd theta0 = gtc::inertialParameters(robot, cols);
    theta0.head(10 * N) = gtc::nearestPhysical(theta0.head(10 * N), 1e-5);
    gtc::RegressorWorkspace rws(robot);
    MatrixXd Y(n, cols.count(robot));
    const gtc::Gains gains = gtcGains(n);
    double smallest = 1e300, largest = 0.0;  // ||dt/(2 gamma) P G||_1 over the steps
    for (const double gamma : {1e6, 1.0, 0.1, 0.01}) {
      gtc::AdaptationOptions o;
      o.law = gtc::AdaptationLaw::kNatural;
      o.gamma = VectorXd::Constant(1, gamma);
      gtc::AdaptiveController c(robot, gains, o, theta0);
      for (int t = 0; t < 10; ++t) {
        const VectorXd q = randomVector(gen, n, 1.5), qd = randomVector(gen, n, 1.0),
                       q_des = q + randomVector(gen, n, 0.05), qd_des = randomVector(gen, n, 1.0),
                       qdd_des = randomVector(gen, n, 3.0);
        // the law's errors (2), (7), (8)
        const VectorXd q_err = q - q_des, qd_err = qd - qd_des;
        const VectorXd qd_ref = qd_des - gains.Omega.cwiseProduct(q_err),
                       qdd_ref = qdd_des - gains.Omega.cwiseProduct(qd_err),
                       s = qd_err + gains.Omega.cwiseProduct(q_err);
        ASSERT_EQ(gtc::passivityRegressor(robot, rws, q, qd, qd_ref, qdd_ref, Y, cols), gtc::Status::kOk);
        const VectorXd yts = Y.transpose() * s;
        c.reset();  // every step from theta0 (a large gain would make the estimate run off)
        const VectorXd before = c.parameters();
        VectorXd tau(n);
        ASSERT_EQ(c.torque(q, qd, q_des, qd_des, qdd_des, tau), gtc::Status::kOk);
        for (int b = 0; b < N; ++b) {
          const Eigen::Matrix4d P = gtc::pseudoInertia(before.segment<10>(10 * b));
          double theta = 0.0;
          const Eigen::Matrix4d expected =
              referenceExponentialMap(P, yts.segment<10>(10 * b), o.dt, gamma, theta);
          const Eigen::Matrix4d got = gtc::pseudoInertia(c.parameters().segment<10>(10 * b));
          // the estimate, and the step itself (a slow step is 1e-9 of P: its own error shows
          // here, above the reference's rounding, ~1e-15 of P)
          EXPECT_LT((got - expected).norm(), 1e-12 * std::max(P.norm(), expected.norm()))
              << robot.name() << " gamma " << gamma;
          EXPECT_LT((got - expected).norm(), 1e-6 * (expected - P).norm() + 1e-14 * P.norm())
              << robot.name() << " gamma " << gamma << " body " << b;
          smallest = std::min(smallest, theta);
          largest = std::max(largest, theta);
        }
      }
      EXPECT_EQ(c.frozenSteps(), 0) << robot.name() << " gamma " << gamma;
    }
    // the range the steps covered (1e-12 to 6.5 on the LWR, to 10 on the Panda): steps of
    // degree 1 (theta^2 / 2 <= 1e-17) and scaled ones
    EXPECT_LT(smallest, 4e-9) << robot.name();
    EXPECT_GT(largest, 2.0) << robot.name();  // two halvings at least
  }
}
