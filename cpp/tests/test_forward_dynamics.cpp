// Forward dynamics by CRBA + L D L^T + RNEA (gtc::forwardDynamicsCholesky)
// against Pinocchio's articulated-body algorithm on every example arm, with
// and without armature; its refusals; the plant's forward_dynamics option;
// and no heap allocation in either (every malloc of the process is counted).
#include "gtc/dynamics.hpp"
#include "gtc/plant.hpp"
#include "test_arms.hpp"

#include <pinocchio/algorithm/aba.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "alloc_counter.hpp"

namespace {

using Eigen::VectorXd;
using gtc_test::randomConfiguration;
using gtc_test::randomVector;
using gtc_test::trials;

// the example-robot-data arms (as gtc.Robot.example builds them), the
// inline three-joint arm and the branched tree, each without and with armature
std::vector<gtc::Robot> exampleArms() {
  struct Arm {
    const char* path;
    std::vector<std::string> locked;
  };
  const std::vector<Arm> arms = {
      {"/panda_description/urdf/panda.urdf", {"panda_finger_joint1", "panda_finger_joint2"}},
      {"/ur_description/urdf/ur3_robot.urdf", {}},
      {"/ur_description/urdf/ur5_robot.urdf", {}},
      {"/ur_description/urdf/ur10_robot.urdf", {}},
      {"/kinova_description/robots/kinova.urdf", {}},
      {"/xarm_description/urdf/xarm7.urdf", {}},
      {"/z1_description/urdf/z1.urdf", {"jointGripper"}},
  };
  std::vector<gtc::Robot> out;
  for (const double armature : {0.0, 0.05}) {
    for (const Arm& arm : arms) {
      gtc::RobotOptions o;
      o.locked_joints = arm.locked;
      if (armature > 0) o.armature = VectorXd::Constant(1, armature);
      out.push_back(gtc::Robot::fromUrdfFile(gtc_test::robotsDir() + arm.path, o));
    }
    gtc::RobotOptions o;
    if (armature > 0) o.armature = VectorXd::Constant(1, armature);
    out.push_back(gtc::Robot::fromUrdfString(gtc_test::kThreeJointUrdf, o));
    out.push_back(gtc::Robot::fromUrdfString(gtc_test::kBranchedTreeUrdf, o));
  }
  return out;
}

TEST(ForwardDynamicsCholesky, EqualsPinocchioAbaOnEveryExampleArm) {
  std::mt19937 gen{11};
  for (const gtc::Robot& robot : exampleArms()) {
    const pinocchio::Model& model = robot.model();
    pinocchio::Data ref(model);
    gtc::Workspace ws(robot);
    const int n = robot.nv();
    VectorXd qdd(n);
    double worst = 0.0;
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomConfiguration(gen, robot);
      const VectorXd qd = randomVector(gen, n, 2.0);
      const VectorXd tau = randomVector(gen, n, 20.0);
      ASSERT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau, qdd), gtc::Status::kOk);
      // independent: Pinocchio's articulated-body algorithm, its own Data
      const VectorXd expected = pinocchio::aba(model, ref, q, qd, tau);
      worst = std::max(worst, (qdd - expected).norm() / expected.norm());
    }
    EXPECT_LT(worst, 1e-12) << robot.name() << ", armature " << model.armature[0];
  }
}

TEST(ForwardDynamicsCholesky, StatusOnBadInput) {
  const gtc::Robot robot = gtc_test::panda();
  gtc::Workspace ws(robot);
  const int n = robot.nv();
  VectorXd q = VectorXd::Constant(n, 0.1), qd = VectorXd::Zero(n), tau = VectorXd::Ones(n);
  VectorXd qdd = VectorXd::Constant(n, 3.0), short_out(n - 1);
  EXPECT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau, short_out), gtc::Status::kInvalidSize);
  EXPECT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q.head(n - 1), qd, tau, qdd),
            gtc::Status::kInvalidSize);
  EXPECT_EQ(qdd, VectorXd::Constant(n, 3.0));  // untouched
  tau[2] = std::nan("");
  EXPECT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau, qdd), gtc::Status::kNonFinite);
  EXPECT_EQ(qdd, VectorXd::Zero(n));
  // a workspace built for another robot
  gtc::Workspace other(gtc_test::threeJoint());
  tau[2] = 1.0;
  EXPECT_EQ(gtc::forwardDynamicsCholesky(robot, other, q, qd, tau, qdd), gtc::Status::kInvalidSize);
  // finite inputs whose result overflows (M^-1 has entries > 1 at the wrist):
  // reported, as Pinocchio's ABA reports it, never returned as a valid qdd
  const VectorXd huge = VectorXd::Constant(n, 1e308);
  EXPECT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q, qd, huge, qdd), gtc::Status::kNonFiniteResult);
  EXPECT_EQ(gtc::forwardDynamics(robot, ws, q, qd, huge, qdd), gtc::Status::kNonFiniteResult);
}

// two plants on one arm that differ only in forward_dynamics, driven by the
// same torques (friction on, so every stage's torque differs): the same run
gtc::PlantOptions plantOptions(const gtc::Robot& robot, gtc::Integrator integrator,
                               gtc::ForwardDynamics fd) {
  gtc::PlantOptions o;
  o.integrator = integrator;
  o.forward_dynamics = fd;
  o.viscous = VectorXd::Constant(robot.nv(), 0.5);
  o.coulomb = VectorXd::Constant(robot.nv(), 0.3);
  return o;
}

TEST(PlantForwardDynamics, CholeskyAndAbaPlantsRunTheSameSteps) {
  std::mt19937 gen{5};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    for (const gtc::Integrator integ : {gtc::Integrator::kRK4, gtc::Integrator::kSemiImplicitEuler}) {
      gtc::Plant aba(robot, plantOptions(robot, integ, gtc::ForwardDynamics::kABA));
      gtc::Plant chol(robot, plantOptions(robot, integ, gtc::ForwardDynamics::kCholesky));
      const VectorXd q0 = randomConfiguration(gen, robot), qd0 = randomVector(gen, n, 1.0);
      ASSERT_EQ(aba.reset(q0, qd0), gtc::Status::kOk);
      ASSERT_EQ(chol.reset(q0, qd0), gtc::Status::kOk);
      const VectorXd zero = VectorXd::Zero(n);
      double worst = 0.0;
      for (int k = 0; k < 100; ++k) {
        const VectorXd tau = randomVector(gen, n, 5.0);
        ASSERT_EQ(aba.step(tau, zero), gtc::Status::kOk);
        ASSERT_EQ(chol.step(tau, zero), gtc::Status::kOk);
        worst = std::max(worst, (chol.qd() - aba.qd()).norm() / aba.qd().norm());
        worst = std::max(worst, (chol.q() - aba.q()).norm() / aba.q().norm());
      }
      EXPECT_LT(worst, 1e-12) << robot.name();
      // and the motion is not trivial
      EXPECT_GT((aba.q() - q0).norm(), 1e-3) << robot.name();
    }
  }
}

TEST(PlantForwardDynamics, AnUnknownMethodIsRefusedByName) {
  const gtc::Robot robot = gtc_test::threeJoint();
  gtc::PlantOptions o;
  o.forward_dynamics = static_cast<gtc::ForwardDynamics>(7);
  try {
    gtc::Plant plant(robot, o);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "forward_dynamics: expected 0 (aba) or 1 (cholesky), got 7");
  }
}

TEST(RealTime, ForwardDynamicsCholeskyAndItsPlantAllocateNothing) {
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    gtc::Workspace ws(robot);
    VectorXd q = VectorXd::Constant(n, 0.1), qd = VectorXd::Constant(n, 0.2);
    const VectorXd tau = VectorXd::Constant(n, 0.5), zero = VectorXd::Zero(n);
    VectorXd qdd(n);
    gtc::Plant rk4(robot, plantOptions(robot, gtc::Integrator::kRK4, gtc::ForwardDynamics::kCholesky));
    gtc::Plant euler(robot, plantOptions(robot, gtc::Integrator::kSemiImplicitEuler,
                                         gtc::ForwardDynamics::kCholesky));
    rk4.reset(q, qd);
    euler.reset(q, qd);
    int bad = 0;
    auto calls = [&](int k) {
      q[k % n] += 1e-4;  // a new state each call
      bad += gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau, qdd) != gtc::Status::kOk;
      bad += rk4.step(tau, zero) != gtc::Status::kOk;
      bad += euler.step(tau, zero) != gtc::Status::kOk;
    };
    calls(0);  // warm up
    long allocations = 0;
    {
      gtc_alloc::Guard guard;
      for (int k = 1; k <= 10000; ++k) calls(k);
      allocations = guard.count();
    }
    EXPECT_EQ(bad, 0) << robot.name();
    EXPECT_EQ(allocations, 0) << robot.name();
  }
}

}  // namespace
