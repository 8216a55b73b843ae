// Speed of the elastic-joint closed loop (gtc::ElasticPlant under the GTC)
// against its floor: what its substeps must cost in forward-dynamics calls
// (gtc::forwardDynamicsCholesky, the plant's own),
//   trapezoidal: per substep one (of the link model with S on the diagonal);
//   RK4:         per substep four;
// each run the same number of times as in the rollout, alternated with the
// rollout in one process (both sides of each ratio measured in pairs).
// Prints one JSON object per line.
//
//   bench_elastic <arm.urdf> <name> --stiffness k1,..,kn --motor-inertia b1,..,bn
//       [--damping ..] [--shaped-inertia ..] [--torque-damping ..] [--motor-viscous ..]
//       [--motor-coulomb ..] [--H h1,..,hn] [--k 10] [--seconds 2] [--repetitions 11]
//       [--max-step-omega 1]
//
// benchmarks/elastic.py runs it with the LWR IV+ parameters of
// gtc.models.lwr4plus_elastic.
#include <gtc/controller.hpp>
#include <gtc/dynamics.hpp>
#include <gtc/elastic_plant.hpp>
#include <gtc/plant.hpp>
#include <gtc/robot.hpp>
#include <gtc/rollout.hpp>


#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::MatrixXd;
using Eigen::VectorXd;

volatile double sink = 0;

VectorXd parseList(const std::string& text, int n) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  if (v.size() == 1) return VectorXd::Constant(n, v[0]);
  if (static_cast<int>(v.size()) != n) {
    std::fprintf(stderr, "expected 1 or %d values, got %zu in '%s'\n", n, v.size(), text.c_str());
    std::exit(2);
  }
  return Eigen::Map<VectorXd>(v.data(), n);
}

double seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double quantile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * (v.size() - 1))];
}

}  // namespace

// the per-repetition samples as a JSON list of scale / x (real-time factor -> us per period)
std::string jsonList(const std::vector<double>& x, double scale) {
  std::string out = "[";
  char buf[32];
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4f", i ? ", " : "", scale / x[i]);
    out += buf;
  }
  return out + "]";
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s <arm.urdf> <name> --stiffness .. --motor-inertia .. [options]\n", argv[0]);
    return 2;
  }
  const gtc::Robot robot = gtc::Robot::fromUrdfFile(argv[1]);
  const std::string name = argv[2];
  const int n = robot.nv();
  gtc::ElasticOptions e;
  VectorXd H = VectorXd::Constant(n, 10.0);
  double k_over_H = 10.0, sim_seconds = 2.0, max_step_omega = 1.0;
  int reps = 11;
  for (int a = 3; a + 1 < argc; a += 2) {
    const std::string key = argv[a], value = argv[a + 1];
    if (key == "--stiffness") e.stiffness = parseList(value, n);
    else if (key == "--motor-inertia") e.motor_inertia = parseList(value, n);
    else if (key == "--damping") e.damping = parseList(value, n);
    else if (key == "--shaped-inertia") e.shaped_inertia = parseList(value, n);
    else if (key == "--torque-damping") e.torque_damping = parseList(value, n);
    else if (key == "--motor-viscous") e.motor_viscous = parseList(value, n);
    else if (key == "--motor-coulomb") e.motor_coulomb = parseList(value, n);
    else if (key == "--H") H = parseList(value, n);
    else if (key == "--k") k_over_H = std::stod(value);
    else if (key == "--seconds") sim_seconds = std::stod(value);
    else if (key == "--repetitions") reps = std::stoi(value);
    else if (key == "--max-step-omega") max_step_omega = std::stod(value);
    else {
      std::fprintf(stderr, "unknown option %s\n", key.c_str());
      return 2;
    }
  }
  e.max_step_omega = max_step_omega;

  // the paper's Exp. 1 setting: GTC at 1 kHz, K = k H, Omega = 30, all joints on cosines
  const double dt = 1e-3;
  const int T = static_cast<int>(std::lround(sim_seconds / dt));
  gtc::Gains gains{k_over_H * H, VectorXd::Constant(n, 30.0), gtc::Damping::diag(H)};
  gtc::TrackingController ctrl(robot, gains);
  gtc::RowMatrix qr(T, n), qdr(T, n), qddr(T, n), ext = gtc::RowMatrix::Zero(T, n);
  for (int k = 0; k < T; ++k)
    for (int i = 0; i < n; ++i) {
      const double w = 2 * M_PI / 5.0, t = k * dt, amp = 0.4;
      const double q0 = i == 1 ? 0.5 : (i == 3 ? -1.2 : (i == 5 ? 0.6 : 0.0));
      qr(k, i) = q0 + amp * (1 - std::cos(w * t));
      qdr(k, i) = amp * w * std::sin(w * t);
      qddr(k, i) = amp * w * w * std::cos(w * t);
    }
  // the realism of the paper's experiments: measured position with noise,
  // filtered-difference velocity, one tick of delay, torque-sensor noise
  gtc::PlantOptions po;
  po.dt = dt;
  po.q_noise_std = 2e-5;
  po.velocity = gtc::VelocitySensor::kFilteredDifference;
  po.velocity_cutoff = 200.0;
  po.delay_ticks = 1;
  po.torque_limit = robot.torqueLimit();
  e.torque_noise_std = 0.05;
  gtc::RolloutOptions ro;
  ro.log_lyapunov = false;
  ro.max_error = 10.0;
  gtc::RolloutLog log(T, n, true);

  // the GTC tick alone, for reference
  {
    VectorXd tau(n);
    const int calls = 20000;
    std::vector<double> ns(reps);
    for (double& x : ns) {
      const auto t0 = Clock::now();
      for (int c = 0; c < calls; ++c) {
        ctrl.torque(qr.row(c % T).transpose(), qdr.row(c % T).transpose(), qr.row(c % T).transpose(),
                    qdr.row(c % T).transpose(), qddr.row(c % T).transpose(), tau);
        sink += tau[0];
      }
      x = 1e9 * seconds(t0) / calls;
    }
    std::printf("{\"kind\": \"call\", \"robot\": \"%s\", \"name\": \"GTC tick\", \"median_ns\": %.1f}\n",
                name.c_str(), median(ns));
  }

  for (int integrator = 0; integrator < 2; ++integrator) {
    e.integrator = static_cast<gtc::ElasticIntegrator>(integrator);
    gtc::ElasticPlant plant(robot, po, e);
    const long substeps_per_run = static_cast<long>(T) * plant.innerSteps() * plant.substeps();

    // the floor: the substeps' own forward-dynamics calls (gtc's CRBA + L^T D L
    // + RNEA, as the plant makes them) on a moving state
    gtc::Workspace fws(robot);
    const int calls_per_substep = integrator == 0 ? 1 : 4;
    VectorXd q = qr.row(0).transpose(), v = VectorXd::Constant(n, 0.3), tau = VectorXd::Zero(n),
             a = VectorXd::Zero(n);
    auto floor_run = [&] {
      for (long s = 0; s < substeps_per_run; ++s) {
        q[s % n] += 1e-7;
        for (int c = 0; c < calls_per_substep; ++c) {
          gtc::forwardDynamicsCholesky(robot, fws, q, v, tau, a);
          sink += a[0];
        }
      }
    };
    auto rollout_run = [&] {
      plant.reset(qr.row(0).transpose(), qdr.row(0).transpose());
      gtc::rollout(plant, ctrl, nullptr, qr, qdr, qddr, ext, ro, log);
    };
    rollout_run();  // warm up
    floor_run();
    std::vector<double> rt, floor_rt, ratio;
    for (int r = 0; r < reps; ++r) {
      auto t0 = Clock::now();
      rollout_run();
      const double t_roll = seconds(t0);
      t0 = Clock::now();
      floor_run();
      const double t_floor = seconds(t0);
      rt.push_back(log.ticks * dt / t_roll);
      floor_rt.push_back(T * dt / t_floor);
      ratio.push_back(t_roll / t_floor);
    }
    std::printf(
        "{\"kind\": \"elastic_rollout\", \"robot\": \"%s\", \"integrator\": \"%s\", "
        "\"inner_steps\": %d, \"substeps\": %d, \"omega_max\": %.0f, \"max_step_omega\": %g, "
        "\"real_time_factor\": %.1f, \"rt_p25\": %.1f, \"rt_p75\": %.1f, "
        "\"floor_real_time_factor\": %.1f, \"ratio_to_floor\": %.3f, \"ratio_p25\": %.3f, "
        "\"ratio_p75\": %.3f, \"us_per_control_period\": %.2f, \"floor_us_per_control_period\": %.2f, "
        "\"ticks\": %d, \"failure\": \"%s\", \"repetitions\": %d, "
        "\"us_per_period_samples\": %s, \"floor_us_per_period_samples\": %s}\n",
        name.c_str(), integrator == 0 ? "trapezoidal" : "rk4", plant.innerSteps(), plant.substeps(),
        plant.omegaMax(), max_step_omega, median(rt), quantile(rt, 0.25), quantile(rt, 0.75),
        median(floor_rt), median(ratio), quantile(ratio, 0.25), quantile(ratio, 0.75),
        1e6 * dt / median(rt), 1e6 * dt / median(floor_rt), log.ticks, gtc::toString(log.failure),
        reps, jsonList(rt, 1e6 * dt).c_str(), jsonList(floor_rt, 1e6 * dt).c_str());
  }

  // the rigid plant on the same loop (RK4, one step per period), for reference
  {
    gtc::Plant plant(robot, po);
    gtc::RolloutLog rlog(T, n);
    std::vector<double> rt;
    for (int r = 0; r < reps; ++r) {
      plant.reset(qr.row(0).transpose(), qdr.row(0).transpose());
      const auto t0 = Clock::now();
      gtc::rollout(plant, ctrl, nullptr, qr, qdr, qddr, ext, ro, rlog);
      rt.push_back(rlog.ticks * dt / seconds(t0));
    }
    std::printf("{\"kind\": \"rigid_rollout\", \"robot\": \"%s\", \"real_time_factor\": %.1f, "
                "\"failure\": \"%s\"}\n",
                name.c_str(), median(rt), gtc::toString(rlog.failure));
  }
  return sink == 12345.678 ? 1 : 0;
}
