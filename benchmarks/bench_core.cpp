// C++ timings of the controller tick against its floor and the naive form,
// latency percentiles with a heap-allocation count, and rollout speed.
// Prints one JSON object per line; benchmarks/run.py turns them into a table.
//
//   bench_core <arm.urdf> <name> [--locked j1,j2] [--armature a] [--repetitions R]
#include <gtc/controller.hpp>
#include <gtc/dynamics.hpp>
#include <gtc/plant.hpp>
#include <gtc/robot.hpp>
#include <gtc/rollout.hpp>
#include <gtc/task_controller.hpp>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::MatrixXd;
using Eigen::VectorXd;

volatile double sink = 0;

// median and spread (25th, 75th percentile) of per-call ns over repetitions
template <typename F>
void timeIt(const std::string& robot, const std::string& name, int reps, int calls, F&& f) {
  std::vector<double> ns(reps);
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    for (int c = 0; c < calls; ++c) f();
    ns[r] = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / calls;
  }
  std::sort(ns.begin(), ns.end());
  std::printf("{\"kind\": \"call\", \"robot\": \"%s\", \"name\": \"%s\", \"median_ns\": %.2f, "
              "\"p25_ns\": %.2f, \"p75_ns\": %.2f, \"repetitions\": %d}\n",
              robot.c_str(), name.c_str(), ns[reps / 2], ns[reps / 4], ns[3 * reps / 4], reps);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s <arm.urdf> <name> [--locked a,b] [--armature x] [--repetitions R]\n", argv[0]);
    return 2;
  }
  gtc::RobotOptions options;
  int reps = 31;
  double armature = 0.0;
  for (int i = 3; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--locked") && i + 1 < argc) {
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) options.locked_joints.push_back(item);
    } else if (!std::strcmp(argv[i], "--armature") && i + 1 < argc) {
      armature = std::stod(argv[++i]);
    } else if (!std::strcmp(argv[i], "--repetitions") && i + 1 < argc) {
      reps = std::stoi(argv[++i]);
    }
  }
  if (armature > 0) options.armature = VectorXd::Constant(1, armature);
  const gtc::Robot robot = gtc::Robot::fromUrdfFile(argv[1], options);
  const std::string name = argv[2];
  const pinocchio::Model& model = robot.model();
  pinocchio::Data data(model);
  const int n = robot.nv();

  std::mt19937 gen{42};
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VectorXd q(n), qd(n), q_des(n), qd_des(n), qdd_des(n), tau(n), g(n);
  for (int i = 0; i < n; ++i) {
    q[i] = 0.5 * u(gen);
    qd[i] = u(gen);
    q_des[i] = q[i] + 0.01 * u(gen);
    qd_des[i] = u(gen);
    qdd_des[i] = u(gen);
  }
  const VectorXd K = VectorXd::Constant(n, 500.0), Omega = VectorXd::Constant(n, 30.0),
                 H = VectorXd::Constant(n, 10.0);
  gtc::TrackingController ctrl(robot, {K, Omega, gtc::Damping::diag(H)});
  gtc::Workspace ws(robot);
  MatrixXd C(n, n);
  const int calls = 2000;

  // the floor, the tick, the naive tick
  timeIt(name, "pinocchio::rnea", reps, calls, [&] { sink += pinocchio::rnea(model, data, q, qd, qdd_des)[0]; });
  timeIt(name, "pinocchio::aba", reps, calls, [&] { sink += pinocchio::aba(model, data, q, qd, tau)[0]; });
  timeIt(name, "gtc::passivityTorque", reps, calls, [&] {
    gtc::passivityTorque(robot, ws, q, qd, qd_des, qdd_des, tau);
    sink += tau[0];
  });
  timeIt(name, "gtc GTC tick", reps, calls, [&] {
    ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau);
    sink += tau[0];
  });
  VectorXd q_err(n), qd_ref(n), qdd_ref(n), s(n);
  timeIt(name, "naive GTC tick (crba + coriolis + gravity)", reps, calls, [&] {
    q_err = q - q_des;
    qd_ref = qd_des - Omega.cwiseProduct(q_err);
    qdd_ref = qdd_des - Omega.cwiseProduct(qd - qd_des);
    s = qd - qd_ref;
    pinocchio::crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose();
    C = pinocchio::computeCoriolisMatrix(model, data, q, qd);
    g = pinocchio::computeGeneralizedGravity(model, data, q);
    tau.noalias() = data.M * qdd_ref;
    tau.noalias() += C * qd_ref;
    tau += g - K.cwiseProduct(q_err) - H.cwiseProduct(s);
    sink += tau[0];
  });

  // the task-space tick (pose + joints to make the task square; position only for 3 joints)
  {
    gtc::TaskSpec task;
    task.frame = robot.eeFrame();
    task.orientation = n >= 6;
    for (int j = 0; task.size() < n; ++j) task.joints.push_back(j);
    gtc::TaskTrackingController tctrl(
        robot, task, {VectorXd::Constant(n, 500.0), VectorXd::Constant(n, 20.0), VectorXd::Constant(n, 10.0)});
    VectorXd qt = q;
    tctrl.taskState(qt, qd);
    const VectorXd x = tctrl.internals().x, z = VectorXd::Zero(n);
    timeIt(name, "gtc task-space tick (34)", reps, calls, [&] {
      tctrl.torque(qt, qd, x, z, z, tau);
      sink += tau[0];
    });
  }

  // latency percentiles over 10^6 ticks, allocations counted
  {
    const int N = 1000000;
    std::vector<float> lat(N);
    for (int k = 0; k < 1000; ++k) ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau);
    long allocs = 0;
    {
      gtc_alloc::Guard guard;
      for (int k = 0; k < N; ++k) {
        q[k % n] += 1e-7;
        const auto t0 = Clock::now();
        ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau);
        lat[k] = static_cast<float>(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
      }
      allocs = guard.count();
    }
    std::sort(lat.begin(), lat.end());
    std::printf("{\"kind\": \"latency\", \"robot\": \"%s\", \"name\": \"gtc GTC tick\", \"calls\": %d, "
                "\"p50_ns\": %.0f, \"p99_ns\": %.0f, \"p999_ns\": %.0f, \"max_ns\": %.0f, "
                "\"allocations\": %ld}\n",
                name.c_str(), N, lat[N / 2], lat[N * 99 / 100], lat[N * 999 / 1000], lat[N - 1], allocs);
  }

  // rollout speed: 1 kHz control, 5 s, hold-and-swing trajectory
  for (int integrator = 0; integrator < 2; ++integrator) {
    const int T = 5000;
    gtc::RowMatrix qr(T, n), qdr(T, n), qddr(T, n), ext = gtc::RowMatrix::Zero(T, n);
    for (int k = 0; k < T; ++k)
      for (int i = 0; i < n; ++i) {
        const double w = 2 * M_PI * 0.5, t = k * 1e-3;
        qr(k, i) = 0.2 * std::sin(w * t);
        qdr(k, i) = 0.2 * w * std::cos(w * t);
        qddr(k, i) = -0.2 * w * w * std::sin(w * t);
      }
    gtc::PlantOptions po;
    po.integrator = static_cast<gtc::Integrator>(integrator);
    gtc::Plant plant(robot, po);
    gtc::RolloutLog log(T, n);
    gtc::RolloutOptions ro;
    ro.log_lyapunov = false;
    std::vector<double> rates(std::max(3, reps / 5));
    for (double& rate : rates) {
      plant.reset(qr.row(0).transpose(), qdr.row(0).transpose());
      const auto t0 = Clock::now();
      gtc::rollout(plant, ctrl, nullptr, qr, qdr, qddr, ext, ro, log);
      rate = log.ticks / std::chrono::duration<double>(Clock::now() - t0).count();
    }
    std::sort(rates.begin(), rates.end());
    std::printf("{\"kind\": \"rollout\", \"robot\": \"%s\", \"name\": \"gtc rollout (%s)\", "
                "\"steps_per_s\": %.0f, \"p25\": %.0f, \"p75\": %.0f, \"failure\": \"%s\"}\n",
                name.c_str(), integrator == 0 ? "RK4" : "semi-implicit Euler",
                rates[rates.size() / 2], rates[rates.size() / 4], rates[3 * rates.size() / 4],
                gtc::toString(log.failure));
  }
  return sink == 12345.678 ? 1 : 0;
}
