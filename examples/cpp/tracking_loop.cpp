// A GTC controller in a fixed-rate 1 kHz loop (mirrored by examples/tracking_loop.py).
//
//   tracking_loop <arm.urdf> [--seconds T] [--no-sleep]
//
// The "robot" here is the rigid-body model itself, integrated with
// semi-implicit Euler at 10 kHz; on a real arm, replace plantStep() by the
// robot's interface (read q, qd; write tau). Everything inside the loop is
// allocation-free and noexcept; setup (model, controller) happens before it.
#include <gtc/controller.hpp>
#include <gtc/dynamics.hpp>
#include <gtc/robot.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s <arm.urdf> [--seconds T] [--no-sleep]\n", argv[0]);
    return 2;
  }
  double seconds = 2.0;
  bool sleep = true;
  for (int i = 2; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = std::stod(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-sleep")) sleep = false;
  }

  // setup: the model (gripper fingers locked if there are any) and the controller
  gtc::RobotOptions options;
  const gtc::Robot probe = gtc::Robot::fromUrdfFile(argv[1]);
  for (const std::string& name : probe.jointNames())
    if (name.find("finger") != std::string::npos) options.locked_joints.push_back(name);
  const gtc::Robot robot = gtc::Robot::fromUrdfFile(argv[1], options);
  const int n = robot.nv();
  const Eigen::VectorXd H = Eigen::VectorXd::Constant(n, 10.0);  // [Nms/rad]
  const Eigen::VectorXd Omega = Eigen::VectorXd::Constant(n, 20.0);  // [1/s]
  const Eigen::VectorXd K = 100.0 * H;  // [Nm/rad]: K_eff = K + H Omega = 1200 Nm/rad
  gtc::TrackingController ctrl(robot, {K, Omega, gtc::Damping::diag(H)});
  std::printf("%s: %d joints, certificate %s\n", robot.name().c_str(), n,
              gtc::toString(ctrl.certificate()));

  // desired: q_des = q0 + A sin(w t) on every joint; the arm starts 0.05 rad off
  const double dt = 1e-3, A = 0.3, w = 2.0 * M_PI * 0.5;
  Eigen::VectorXd q0 = 0.5 * (robot.positionLower() + robot.positionUpper());
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(q0[i])) q0[i] = 0.0;
  Eigen::VectorXd q = q0.array() + 0.05, qd = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd q_des(n), qd_des(n), qdd_des(n), tau(n), qdd(n);
  gtc::Workspace plant(robot);
  auto plantStep = [&](const Eigen::VectorXd& torque) {
    for (int k = 0; k < 10; ++k) {
      gtc::forwardDynamics(robot, plant, q, qd, torque, qdd);
      qd += 0.1 * dt * qdd;
      q += 0.1 * dt * qd;
    }
  };

  // the 1 kHz loop
  const int ticks = static_cast<int>(std::lround(seconds / dt));
  double err_first = 0, err_last = 0, tick_max_us = 0, tick_sum_us = 0;
  auto next = std::chrono::steady_clock::now();
  for (int k = 0; k < ticks; ++k) {
    const double t = k * dt;
    q_des = q0.array() + A * std::sin(w * t);
    qd_des.setConstant(A * w * std::cos(w * t));
    qdd_des.setConstant(-A * w * w * std::sin(w * t));

    const auto t0 = std::chrono::steady_clock::now();
    const gtc::Status status = ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau);
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (status != gtc::Status::kOk) {
      std::fprintf(stderr, "tick %d: %s\n", k, gtc::toString(status));
      return 1;
    }
    tick_max_us = std::max(tick_max_us, us);
    tick_sum_us += us;

    plantStep(tau);
    const double e = (q - q_des).norm();
    if (k < ticks / 10) err_first = std::max(err_first, e);
    if (k >= ticks - ticks / 10) err_last = std::max(err_last, e);
    if (sleep) {
      next += std::chrono::microseconds(1000);
      std::this_thread::sleep_until(next);
    }
  }
  std::printf("max |q_err| [rad]: first 10%% %.3e, last 10%% %.3e\n", err_first, err_last);
  std::printf("controller tick [us]: mean %.2f, max %.2f\n", tick_sum_us / ticks, tick_max_us);
  return err_last < err_first ? 0 : 1;
}
