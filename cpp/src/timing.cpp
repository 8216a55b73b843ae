#include "gtc/timing.hpp"

#include "gtc/controller.hpp"
#include "gtc/dynamics.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

namespace gtc {
namespace {

template <typename F>
double medianNs(int calls, int samples, F&& f) {
  std::vector<double> t(samples);
  for (int s = 0; s < samples; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int c = 0; c < calls; ++c) f();
    const auto t1 = std::chrono::steady_clock::now();
    t[s] = std::chrono::duration<double, std::nano>(t1 - t0).count() / calls;
  }
  std::nth_element(t.begin(), t.begin() + samples / 2, t.end());
  return t[samples / 2];
}

}  // namespace

DynamicsTiming timeDynamics(const Robot& robot, int calls, int samples, std::uint32_t seed) {
  if (calls < 1) throw std::invalid_argument("calls: expected >= 1, got " + std::to_string(calls));
  if (samples < 1)
    throw std::invalid_argument("samples: expected >= 1, got " + std::to_string(samples));
  const int n = robot.nv();
  std::mt19937 gen{seed};
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd q(n), qd(n), qd_ref(n), qdd(n), tau(n);
  for (int i = 0; i < n; ++i) {
    const double lo = std::isfinite(robot.positionLower()[i]) ? robot.positionLower()[i] : -M_PI;
    const double hi = std::isfinite(robot.positionUpper()[i]) ? robot.positionUpper()[i] : M_PI;
    q[i] = lo + 0.5 * (unit(gen) + 1.0) * (hi - lo);
    qd[i] = unit(gen);
    qd_ref[i] = unit(gen);
    qdd[i] = unit(gen);
  }
  Workspace ws(robot);
  Eigen::MatrixXd M(n, n), C(n, n);
  DynamicsTiming r;
  r.mass_matrix = medianNs(calls, samples, [&] { massMatrix(robot, ws, q, M); });
  r.coriolis_matrix = medianNs(calls, samples, [&] { coriolisMatrix(robot, ws, q, qd, C); });
  r.gravity = medianNs(calls, samples, [&] { gravity(robot, ws, q, tau); });
  r.rnea = medianNs(calls, samples, [&] { inverseDynamics(robot, ws, q, qd, qdd, tau); });
  r.passivity_torque =
      medianNs(calls, samples, [&] { passivityTorque(robot, ws, q, qd, qd_ref, qdd, tau); });
  gtc::TrackingController ctrl(robot, {Eigen::VectorXd::Constant(n, 100.0),
                                       Eigen::VectorXd::Constant(n, 30.0),
                                       Damping::diag(Eigen::VectorXd::Constant(n, 10.0))});
  const Eigen::VectorXd q_des = q + 0.01 * qd, qd_des = qd_ref;
  r.gtc_torque = medianNs(calls, samples, [&] { ctrl.torque(q, qd, q_des, qd_des, qdd, tau); });
  return r;
}

}  // namespace gtc
