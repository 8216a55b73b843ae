// The one-pass passivity dynamics against Pinocchio's own algorithms, the
// Christoffel property by finite differences, and the model-building errors.
#include "gtc/dynamics.hpp"
#include "gtc/errors.hpp"
#include "test_arms.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <random>

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using gtc_test::expectThrowContaining;
using gtc_test::randomConfiguration;
using gtc_test::randomVector;
using gtc_test::relativeError;
using gtc_test::trials;

TEST(PassivityTorque, EqualsMassCoriolisGravityFromPinocchio) {
  std::mt19937 gen{7};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const pinocchio::Model& model = robot.model();
    pinocchio::Data ref(model);
    gtc::Workspace ws(robot);
    const int n = robot.nv();
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomConfiguration(gen, robot);
      const VectorXd qd = randomVector(gen, n, 2.0);
      const VectorXd vr = randomVector(gen, n, 2.0);
      const VectorXd ar = randomVector(gen, n, 5.0);
      // independent: M from CRBA, C from Pinocchio's Coriolis matrix, g
      pinocchio::crba(model, ref, q);
      ref.M.triangularView<Eigen::StrictlyLower>() = ref.M.transpose();
      const MatrixXd C = pinocchio::computeCoriolisMatrix(model, ref, q, qd);
      const VectorXd g = pinocchio::computeGeneralizedGravity(model, ref, q);
      const VectorXd expected = ref.M * ar + C * vr + g;
      VectorXd tau(n);
      ASSERT_EQ(gtc::passivityTorque(robot, ws, q, qd, vr, ar, tau), gtc::Status::kOk);
      EXPECT_LT(relativeError(tau, expected), 1e-10) << robot.name() << " trial " << t;
    }
  }
}

// gtc's CRBA against Pinocchio's; in between, forward dynamics factors the
// same workspace's matrix in place, and the matrix is filled with junk (as a
// workspace used for another robot of the same size would leave it): the next
// call must see neither
TEST(MassMatrix, EqualsPinocchioCrbaOnEveryArm) {
  std::mt19937 gen{9};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    pinocchio::Data ref(robot.model());
    gtc::Workspace ws(robot);
    const int n = robot.nv();
    MatrixXd M(n, n);
    VectorXd qdd(n);
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomConfiguration(gen, robot);
      pinocchio::crba(robot.model(), ref, q);
      ref.M.triangularView<Eigen::StrictlyLower>() = ref.M.transpose();
      if (t % 2 == 1) ws.H.setConstant(1e3);
      ASSERT_EQ(gtc::massMatrix(robot, ws, q, M), gtc::Status::kOk);
      EXPECT_LT(relativeError(M, ref.M), 1e-12) << robot.name() << " trial " << t;
      EXPECT_EQ(M, M.transpose()) << robot.name();
      ASSERT_EQ(gtc::forwardDynamicsCholesky(robot, ws, q, randomVector(gen, n, 1.0),
                                             randomVector(gen, n, 10.0), qdd),
                gtc::Status::kOk);
    }
  }
}

TEST(PassivityTorque, WithReferenceEqualToVelocityIsRnea) {
  std::mt19937 gen{8};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    pinocchio::Data ref(robot.model());
    gtc::Workspace ws(robot);
    const int n = robot.nv();
    for (int t = 0; t < trials(); ++t) {
      const VectorXd q = randomConfiguration(gen, robot);
      const VectorXd qd = randomVector(gen, n, 2.0);
      const VectorXd a = randomVector(gen, n, 5.0);
      const VectorXd expected = pinocchio::rnea(robot.model(), ref, q, qd, a);
      VectorXd tau(n);
      ASSERT_EQ(gtc::passivityTorque(robot, ws, q, qd, qd, a, tau), gtc::Status::kOk);
      EXPECT_LT(relativeError(tau, expected), 1e-12) << robot.name();
    }
  }
}

TEST(CoriolisMatrix, MdotMinusTwoCIsSkewSymmetric) {
  std::mt19937 gen{9};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    gtc::Workspace ws(robot);
    const int n = robot.nv();
    for (int t = 0; t < 10; ++t) {
      const VectorXd q = randomConfiguration(gen, robot);
      const VectorXd qd = randomVector(gen, n, 1.0);
      // M_dot by central differences along q(t) = q + t qd; error O(h^2)
      const double h = 1e-5;
      MatrixXd Mp(n, n), Mm(n, n), C(n, n);
      gtc::massMatrix(robot, ws, q + h * qd, Mp);
      gtc::massMatrix(robot, ws, q - h * qd, Mm);
      gtc::coriolisMatrix(robot, ws, q, qd, C);
      const MatrixXd N = (Mp - Mm) / (2 * h) - 2 * C;
      const double scale = std::max(1.0, C.norm());
      EXPECT_LT((N + N.transpose()).norm() / scale, 1e-7) << robot.name();
      // and the finite difference is not trivially zero
      EXPECT_GT(((Mp - Mm) / (2 * h)).norm(), 1e-6) << robot.name();
    }
  }
}

TEST(Robot, ContinuousJointIsAnAngleCoordinate) {
  const gtc::Robot robot = gtc_test::threeJoint();
  EXPECT_EQ(robot.nq(), 3);
  EXPECT_EQ(robot.nv(), 3);
  EXPECT_EQ(robot.jointKinds()[0], gtc::JointKind::kContinuous);
  EXPECT_EQ(robot.jointKinds()[2], gtc::JointKind::kPrismatic);
  EXPECT_TRUE(std::isinf(robot.positionUpper()[0]));
  EXPECT_DOUBLE_EQ(robot.torqueLimit()[1], 40.0);
  EXPECT_NEAR(robot.totalMass(), 4.3, 1e-12);
}

TEST(Robot, LockedJointsAndFrames) {
  // the reference is built independently: Pinocchio's own URDF parser and its
  // buildReducedModel with the fingers locked at 0
  const gtc::Robot robot = gtc_test::panda();
  pinocchio::Model full, ref;
  pinocchio::urdf::buildModel(gtc_test::robotsDir() + "/panda_description/urdf/panda.urdf", full);
  const std::vector<pinocchio::JointIndex> locked = {full.getJointId("panda_finger_joint1"),
                                                     full.getJointId("panda_finger_joint2")};
  ref = pinocchio::buildReducedModel(full, locked, pinocchio::neutral(full));
  ASSERT_EQ(robot.nv(), ref.nv);
  EXPECT_EQ(robot.nv(), 7);
  EXPECT_EQ(robot.eeFrameName(), "panda_hand_tcp");
  pinocchio::Data data(ref);
  gtc::Workspace ws(robot);
  std::mt19937 gen{3};
  const pinocchio::FrameIndex tcp = ref.getFrameId("panda_hand_tcp");
  for (int t = 0; t < 10; ++t) {
    const VectorXd q = randomConfiguration(gen, robot);
    // the same M(q) (the locked fingers' masses merged into the hand) ...
    pinocchio::crba(ref, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    MatrixXd M(7, 7);
    ASSERT_EQ(gtc::massMatrix(robot, ws, q, M), gtc::Status::kOk);
    EXPECT_LT((M - data.M).norm() / data.M.norm(), 1e-12);
    // ... and the same end-effector frame, where the reference's frame of that name is
    pinocchio::framesForwardKinematics(ref, data, q);
    Eigen::Vector3d p;
    ASSERT_EQ(gtc::framePosition(robot, ws, q, robot.eeFrame(), p), gtc::Status::kOk);
    EXPECT_LT((p - data.oMf[tcp].translation()).norm(), 1e-12);
  }
  EXPECT_EQ(gtc_test::ur5().eeFrameName(), "wrist_3_link");
}

TEST(Robot, ErrorsNameTheProblem) {
  expectThrowContaining([] { gtc::Robot::fromUrdfFile("/no/such/arm.urdf"); }, "/no/such/arm.urdf");
  expectThrowContaining([] { gtc::Robot::fromUrdfString("<robot name='x'><link name='a'>"); },
                        "malformed XML");
  std::string floating = gtc_test::kThreeJointUrdf;
  floating.replace(floating.find("type=\"continuous\""), 17, "type=\"floating\"");
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(floating); }, "joint 'j1' is floating");
  std::string planar = gtc_test::kThreeJointUrdf;
  planar.replace(planar.find("type=\"prismatic\""), 16, "type=\"planar\"");
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(planar); }, "'j3' has type 'planar'");
  gtc::RobotOptions bad_frame;
  bad_frame.ee_frame = "gripper";
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(gtc_test::kThreeJointUrdf, bad_frame); },
                        "no frame named 'gripper'");
  gtc::RobotOptions bad_lock;
  bad_lock.locked_joints = {"j9"};
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(gtc_test::kThreeJointUrdf, bad_lock); },
                        "no movable joint named 'j9'");
}

TEST(Dynamics, StatusOnBadInput) {
  const gtc::Robot robot = gtc_test::threeJoint();
  gtc::Workspace ws(robot);
  VectorXd q = VectorXd::Zero(3), tau = VectorXd::Ones(3);
  EXPECT_EQ(gtc::passivityTorque(robot, ws, VectorXd::Zero(2), q, q, q, tau),
            gtc::Status::kInvalidSize);
  EXPECT_EQ(tau, VectorXd::Ones(3));  // untouched
  q[1] = std::nan("");
  EXPECT_EQ(gtc::passivityTorque(robot, ws, q, q, q, q, tau), gtc::Status::kNonFinite);
  EXPECT_EQ(tau, VectorXd::Zero(3));
  expectThrowContaining(
      [&] { gtc::checked::passivityTorque(robot, ws, VectorXd::Zero(3), q, q, q, tau); },
      "qd[1]: expected a finite value, got nan");
  expectThrowContaining(
      [&] { gtc::checked::gravity(robot, ws, VectorXd::Zero(4), tau); },
      "q: expected shape (3,), got (4,)");
}

}  // namespace

// the controllers in C++, against the law written out with Pinocchio's own
// M, C, g (the Python suite repeats this through the binding)
#include "gtc/baselines.hpp"
#include "gtc/controller.hpp"

namespace {

struct Terms {
  Eigen::MatrixXd M, C;
  Eigen::VectorXd g;
};

Terms pinTerms(const gtc::Robot& robot, const VectorXd& q, const VectorXd& qd) {
  pinocchio::Data d(robot.model());
  pinocchio::crba(robot.model(), d, q);
  d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose();
  Terms t;
  t.M = d.M;
  t.C = pinocchio::computeCoriolisMatrix(robot.model(), d, q, qd);
  t.g = pinocchio::computeGeneralizedGravity(robot.model(), d, q);
  return t;
}

TEST(Controllers, GtcPdPlusSlotineLiEqualTheirFormulas) {
  std::mt19937 gen{21};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    for (int t = 0; t < 10; ++t) {
      const VectorXd q = randomConfiguration(gen, robot), qd = randomVector(gen, n, 1.0);
      const VectorXd q_des = q + randomVector(gen, n, 0.1), qd_des = randomVector(gen, n, 1.0),
                     qdd_des = randomVector(gen, n, 2.0);
      const VectorXd K = (randomVector(gen, n, 1.0).array() + 2.0) * 100.0;
      const VectorXd Omega = (randomVector(gen, n, 1.0).array() + 2.0) * 10.0;
      const VectorXd h = (randomVector(gen, n, 1.0).array() + 2.0) * 5.0;
      const Terms p = pinTerms(robot, q, qd);
      const VectorXd q_err = q - q_des, qd_err = qd - qd_des;
      const VectorXd qd_ref = qd_des - Omega.cwiseProduct(q_err);
      const VectorXd qdd_ref = qdd_des - Omega.cwiseProduct(qd_err);
      const VectorXd s = qd_err + Omega.cwiseProduct(q_err);
      VectorXd tau(n);
      // GTC, eq. (12), with each form of H
      const Eigen::MatrixXd Hfull = Eigen::MatrixXd(h.asDiagonal()) + Eigen::MatrixXd::Constant(n, n, 0.3);
      const double alpha = 7.0, beta = 2.0;
      const std::vector<std::pair<gtc::Damping, Eigen::MatrixXd>> forms = {
          {gtc::Damping::diag(h), h.asDiagonal()},
          {gtc::Damping::matrix(Hfull), Hfull},
          {gtc::Damping::inertiaScaled(alpha, beta), (alpha + beta) * p.M}};
      for (const auto& [damping, Hm] : forms) {
        gtc::TrackingController ctrl(robot, {K, Omega, damping});
        ASSERT_EQ(ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau), gtc::Status::kOk);
        const VectorXd expected = p.M * qdd_ref + p.C * qd_ref + p.g - K.cwiseProduct(q_err) - Hm * s;
        EXPECT_LT(relativeError(tau, expected), 1e-10) << robot.name();
      }
      // PD+, eq. (3), and Slotine-Li, eq. (6)
      gtc::PDPlus pd(robot, K, gtc::Damping::diag(h));
      pd.torque(q, qd, q_des, qd_des, qdd_des, tau);
      EXPECT_LT(relativeError(tau, p.M * qdd_des + p.C * qd_des + p.g - K.cwiseProduct(q_err) -
                                       h.cwiseProduct(qd_err)),
                1e-10);
      EXPECT_EQ(pd.certificate(), gtc::Certificate::kPDPlus);
      gtc::SlotineLi slc(robot, Omega, gtc::Damping::diag(h));
      slc.torque(q, qd, q_des, qd_des, qdd_des, tau);
      EXPECT_LT(relativeError(tau, p.M * qdd_ref + p.C * qd_ref + p.g - h.cwiseProduct(s)), 1e-10);
      EXPECT_EQ(slc.certificate(), gtc::Certificate::kSlidingVariable);
      // the baselines
      gtc::ComputedTorque ct(robot, K, Omega);
      ct.torque(q, qd, q_des, qd_des, qdd_des, tau);
      EXPECT_LT(relativeError(tau, p.M * (qdd_des - Omega.cwiseProduct(qd_err) - K.cwiseProduct(q_err)) +
                                       p.C * qd + p.g),
                1e-10);
    }
  }
}

TEST(Controllers, Identity16OnTheIdealClosedLoop) {
  // dV/dt = s^T tau_ext - s^T H s - q_err^T K Omega q_err, with qdd from the plant
  std::mt19937 gen{22};
  for (const gtc::Robot& robot : gtc_test::allArms()) {
    const int n = robot.nv();
    for (int t = 0; t < 10; ++t) {
      const VectorXd q = randomConfiguration(gen, robot), qd = randomVector(gen, n, 1.0);
      const VectorXd q_des = q + randomVector(gen, n, 0.1), qd_des = randomVector(gen, n, 1.0),
                     qdd_des = randomVector(gen, n, 2.0), tau_ext = randomVector(gen, n, 5.0);
      const VectorXd K = VectorXd::Constant(n, 300.0), Omega = VectorXd::Constant(n, 20.0),
                     h = VectorXd::Constant(n, 8.0);
      gtc::TrackingController ctrl(robot, {K, Omega, gtc::Damping::diag(h)});
      VectorXd tau(n);
      ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau, true);
      const gtc::Internals& it = ctrl.internals();
      const Terms p = pinTerms(robot, q, qd);
      const VectorXd qdd = p.M.ldlt().solve(tau + tau_ext - p.C * qd - p.g);
      const VectorXd s_dot = qdd - it.qdd_ref;
      const double V_dot = it.s.dot(p.M * s_dot) + 0.5 * it.s.dot((p.C + p.C.transpose()) * it.s) +
                           it.q_err.dot(K.cwiseProduct(it.qd_err));
      const double expected = it.s.dot(tau_ext) - it.s.dot(h.cwiseProduct(it.s)) -
                              it.q_err.dot(K.cwiseProduct(Omega).cwiseProduct(it.q_err));
      EXPECT_NEAR(V_dot, expected, 1e-9 * std::max(1.0, std::abs(expected))) << robot.name();
    }
  }
}

TEST(Controllers, RefusalsNameGainJointAndValue) {
  const gtc::Robot robot = gtc_test::threeJoint();
  const VectorXd h = VectorXd::Constant(3, 10.0), Omega = VectorXd::Constant(3, 30.0);
  expectThrowContaining(
      [&] { gtc::TrackingController(robot, {-1.0 * h * 30.0, Omega, gtc::Damping::diag(h)}); },
      "gamma = K / (H Omega)[0]: expected > -1 (eq. 26; K_eff = K + H Omega > 0), got -1");
  VectorXd bad_omega = Omega;
  bad_omega[1] = -2.0;
  expectThrowContaining([&] { gtc::TrackingController(robot, {h, bad_omega, gtc::Damping::diag(h)}); },
                        "Omega[1]: expected > 0");
  gtc::TrackingController opted(robot, {-2.0 * h * 30.0, Omega, gtc::Damping::diag(h)}, true);
  EXPECT_EQ(opted.certificate(), gtc::Certificate::kNone);
}

}  // namespace

// issue 12: physically inconsistent links, non-finite results, the names in
// refusals
#include "gtc/observer.hpp"
#include "gtc/task_controller.hpp"

#include <Eigen/Eigenvalues>

namespace {

// the three-joint arm with link l2's inertial line replaced
std::string withL2(const std::string& inertial) {
  std::string xml = gtc_test::kThreeJointUrdf;
  const std::size_t start = xml.find("<link name=\"l2\">");
  const std::size_t end = xml.find("</link>", start);
  return xml.replace(start, end - start, "<link name=\"l2\"><inertial>" + inertial + "</inertial>");
}

TEST(Robot, PhysicallyInconsistentLinksAreRefusedOrListed) {
  EXPECT_TRUE(gtc_test::threeJoint().physicalViolations().empty());
  const std::string negative_mass =
      withL2("<origin xyz='0.2 0 0.01'/><mass value='-1'/><inertia ixx='0.01' iyy='0.02' izz='0.02' ixy='0' ixz='0' iyz='0'/>");
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(negative_mass); },
                        "not physically consistent: link 'l2' violates mass > 0: mass = -1 kg");
  const std::string negative_definite =
      withL2("<origin xyz='0.2 0 0.01'/><mass value='2'/><inertia ixx='-0.1' iyy='-0.2' izz='-0.3' ixy='0' ixz='0' iyz='0'/>");
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(negative_definite); },
                        "link 'l2' violates rotational inertia positive definite: mass = 2 kg, principal "
                        "moments of inertia about the CoM (-0.3, -0.2, -0.1) kg m^2");
  const std::string triangle =
      withL2("<origin xyz='0.2 0 0.01'/><mass value='2'/><inertia ixx='0.01' iyy='0.02' izz='0.05' ixy='0' ixz='0' iyz='0'/>");
  expectThrowContaining([&] { gtc::Robot::fromUrdfString(triangle); },
                        "link 'l2' violates triangle inequality I1 + I2 > I3");
  // an identified set may be loaded anyway, and keeps the list
  gtc::RobotOptions ignore;
  ignore.physical = gtc::PhysicalCheck::kIgnore;
  const gtc::Robot robot = gtc::Robot::fromUrdfString(negative_definite, ignore);
  ASSERT_EQ(robot.physicalViolations().size(), 1u);
  EXPECT_EQ(robot.physicalViolations()[0].link, "l2");
  EXPECT_EQ(robot.physicalViolations()[0].condition, "rotational inertia positive definite");
}

TEST(Controllers, NoCertificateWhereTheMassMatrixIsNotPositiveDefinite) {
  gtc::RobotOptions ignore;
  ignore.physical = gtc::PhysicalCheck::kIgnore;
  const gtc::Robot robot = gtc::Robot::fromUrdfString(
      withL2("<origin xyz='0.2 0 0.01'/><mass value='2'/><inertia ixx='-0.1' iyy='-0.2' izz='-0.3' ixy='0' ixz='0' iyz='0'/>"),
      ignore);
  const gtc::MassMatrixSample sample = gtc::sampleMassMatrix(robot);
  ASSERT_FALSE(sample.positive_definite);
  // the reported eigenvalue is M's at that q (Pinocchio's CRBA, Eigen's solver)
  const Terms p = pinTerms(robot, sample.q, VectorXd::Zero(3));
  EXPECT_NEAR(sample.lambda_min, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(p.M).eigenvalues()[0], 1e-12);
  EXPECT_LT(sample.lambda_min, 0.0);
  const VectorXd h = VectorXd::Constant(3, 10.0), Omega = VectorXd::Constant(3, 30.0);
  expectThrowContaining([&] { gtc::TrackingController(robot, {100 * h, Omega, gtc::Damping::diag(h)}); },
                        "robot: M(q) is not positive definite (smallest eigenvalue -");
  gtc::TrackingController opted(robot, {100 * h, Omega, gtc::Damping::diag(h)}, true);
  EXPECT_EQ(opted.certificate(), gtc::Certificate::kNone);
  EXPECT_NE(opted.certificateReason().find("M(q) is not positive definite"), std::string::npos);
  EXPECT_TRUE(gtc::sampleMassMatrix(gtc_test::panda()).positive_definite);
}

TEST(Controllers, SlotineLiNamesOmega) {
  const gtc::Robot robot = gtc_test::threeJoint();
  expectThrowContaining([&] { gtc::SlotineLi(robot, VectorXd::Zero(3), gtc::Damping::diag(VectorXd::Ones(3))); },
                        "Omega[0]: expected > 0 for Slotine-Li");
}

TEST(Dynamics, FiniteInputsWithANonFiniteResult) {
  const gtc::Robot robot = gtc_test::panda();
  const int n = robot.nv();
  gtc::Workspace ws(robot);
  const VectorXd q = VectorXd::Constant(n, 0.3), z = VectorXd::Zero(n), huge = VectorXd::Constant(n, 1e308);
  VectorXd tau(n), g(n);
  gtc::gravity(robot, ws, q, g);
  // dynamics: the status, and the non-finite values stay visible
  EXPECT_EQ(gtc::inverseDynamics(robot, ws, q, huge, z, tau), gtc::Status::kNonFiniteResult);
  EXPECT_FALSE(tau.allFinite());
  EXPECT_EQ(gtc::passivityTorque(robot, ws, q, huge, huge, z, tau), gtc::Status::kNonFiniteResult);
  Eigen::MatrixXd C(n, n);
  EXPECT_EQ(gtc::coriolisMatrix(robot, ws, q, huge, C), gtc::Status::kNonFiniteResult);
  EXPECT_THROW(gtc::checked::inverseDynamics(robot, ws, q, huge, z, tau), gtc::NonFiniteResult);
  // controllers: the status and the safe torque g(q), from Pinocchio here
  const Terms p = pinTerms(robot, q, z);
  const VectorXd K = VectorXd::Constant(n, 100.0), h = VectorXd::Constant(n, 10.0);
  gtc::TrackingController ctrl(robot, {K, VectorXd::Constant(n, 30.0), gtc::Damping::diag(h)});
  EXPECT_EQ(ctrl.torque(q, z, huge, z, z, tau), gtc::Status::kNonFiniteResult);
  EXPECT_LT((tau - p.g).norm(), 1e-12);
  EXPECT_EQ(ctrl.torque(q, z, huge, z, z, tau, true), gtc::Status::kNonFiniteResult);
  gtc::ComputedTorque ct(robot, K, h);
  EXPECT_EQ(ct.torque(q, z, huge, z, z, tau), gtc::Status::kNonFiniteResult);
  EXPECT_LT((tau - p.g).norm(), 1e-12);
  gtc::PDGravity pdg(robot, K, h);
  EXPECT_EQ(pdg.torque(q, z, huge, z, z, tau), gtc::Status::kNonFiniteResult);
  EXPECT_LT((tau - p.g).norm(), 1e-12);
  // the observer keeps its state
  gtc::MomentumObserver obs(robot, VectorXd::Constant(n, 25.0), 1e-3);
  ASSERT_EQ(obs.reset(q, z), gtc::Status::kOk);
  ASSERT_EQ(obs.update(q, z, g), gtc::Status::kOk);
  const VectorXd before = obs.estimate();
  EXPECT_EQ(obs.update(q, VectorXd::Constant(n, 1e200), g), gtc::Status::kNonFiniteResult);
  EXPECT_EQ(obs.estimate(), before);
}

}  // namespace
