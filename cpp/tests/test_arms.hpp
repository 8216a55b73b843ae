// Arms used by the C++ tests: two from the example-robot-data wheel, a small
// inline URDF with a continuous and a prismatic joint, and a branched tree.
#pragma once

#include "gtc/robot.hpp"

#include <Eigen/Core>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace gtc_test {

inline const char* kThreeJointUrdf = R"(<?xml version="1.0"?>
<robot name="three_joint">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.01 0.02 0.1"/><mass value="2.0"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.015" ixy="0.001" ixz="0.002" iyz="-0.001"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0.0 0.01"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0.001" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.0 0.05 0.1"/><mass value="0.8"/>
    <inertia ixx="0.004" iyy="0.005" izz="0.003" ixy="0" ixz="0" iyz="0.0005"/></inertial></link>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit effort="50" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="40" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.2" effort="100" velocity="0.5"/></joint>
</robot>)";

// a branched tree (two branches off l1, a second root at the base) with
// unaligned, negative and diagonal axes, a prismatic joint and a fixed link:
// the recursive passes' parent bookkeeping and axis handling beyond a chain
inline const char* kBranchedTreeUrdf = R"(<?xml version="1.0"?>
<robot name="branched_tree">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.02 -0.01 0.12" rpy="0.2 0 0.1"/><mass value="3.0"/>
    <inertia ixx="0.05" iyy="0.06" izz="0.04" ixy="0.002" ixz="-0.001" iyz="0.003"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0.03 0.05"/><mass value="1.2"/>
    <inertia ixx="0.01" iyy="0.012" izz="0.008" ixy="0.0005" ixz="0" iyz="-0.0004"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.0 0.04 -0.02"/><mass value="0.6"/>
    <inertia ixx="0.003" iyy="0.004" izz="0.002" ixy="0" ixz="0.0002" iyz="0"/></inertial></link>
  <link name="l4"><inertial><origin xyz="-0.05 0.0 0.15"/><mass value="1.5"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0.001" ixz="0.001" iyz="0.001"/></inertial></link>
  <link name="l4_tip"><inertial><origin xyz="0 0 0.05"/><mass value="0.3"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l5"><inertial><origin xyz="0.1 0.1 0.0"/><mass value="0.9"/>
    <inertia ixx="0.006" iyy="0.007" izz="0.005" ixy="-0.0003" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-3" upper="3" effort="80" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.1 0 0.3"/><axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="40" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 0.2 0" rpy="0.4 0 -0.2"/><axis xyz="0 1 1"/>
    <limit lower="-0.1" upper="0.2" effort="100" velocity="0.5"/></joint>
  <joint name="j4" type="revolute"><parent link="l1"/><child link="l4"/>
    <origin xyz="-0.1 0.05 0.3" rpy="0 -0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="40" velocity="2"/></joint>
  <joint name="j4_tip" type="fixed"><parent link="l4"/><child link="l4_tip"/>
    <origin xyz="0 0 0.3"/></joint>
  <joint name="j5" type="continuous"><parent link="base"/><child link="l5"/>
    <origin xyz="0.3 0 0.05"/><axis xyz="-1 0 0"/><limit effort="30" velocity="3"/></joint>
</robot>)";

inline std::string robotsDir() { return GTC_ROBOTS_DIR; }

inline gtc::Robot panda() {
  gtc::RobotOptions o;
  o.locked_joints = {"panda_finger_joint1", "panda_finger_joint2"};
  o.ee_frame = "panda_hand_tcp";
  return gtc::Robot::fromUrdfFile(robotsDir() + "/panda_description/urdf/panda.urdf", o);
}

inline gtc::Robot ur5() {
  return gtc::Robot::fromUrdfFile(robotsDir() + "/ur_description/urdf/ur5_robot.urdf");
}

inline gtc::Robot threeJoint() { return gtc::Robot::fromUrdfString(kThreeJointUrdf); }

inline gtc::Robot branchedTree() { return gtc::Robot::fromUrdfString(kBranchedTreeUrdf); }

inline std::vector<gtc::Robot> allArms() { return {panda(), ur5(), threeJoint(), branchedTree()}; }

// random trials per test: GTC_TEST_TRIALS, else 50
inline int trials() {
  const char* env = std::getenv("GTC_TEST_TRIALS");
  return env ? std::atoi(env) : 50;
}

// uniform in [-scale, scale]^n
inline Eigen::VectorXd randomVector(std::mt19937& gen, int n, double scale) {
  std::uniform_real_distribution<double> d(-scale, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = d(gen);
  return v;
}

// uniform within the joint limits ([-pi, pi] where a limit is infinite)
inline Eigen::VectorXd randomConfiguration(std::mt19937& gen, const gtc::Robot& robot) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd q(robot.nv());
  for (int i = 0; i < robot.nv(); ++i) {
    const double lo = std::isfinite(robot.positionLower()[i]) ? robot.positionLower()[i] : -M_PI;
    const double hi = std::isfinite(robot.positionUpper()[i]) ? robot.positionUpper()[i] : M_PI;
    q[i] = lo + u(gen) * (hi - lo);
  }
  return q;
}

// f() throws, and the message contains `text`
inline void expectThrowContaining(const std::function<void()>& f, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one containing: " << text;
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

// |a - b| / max(1, |b|) (Frobenius norm for matrices)
template <typename A, typename B>
double relativeError(const A& a, const B& b) {
  return (a - b).norm() / std::max(1.0, b.norm());
}

}  // namespace gtc_test
