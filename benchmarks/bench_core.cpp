// The C++ side of make bench: pairs of computations timed alternately in one
// process, and the latency of the controller tick.
//
// A pair (A, B) runs as many short rounds, A B, B A, A B, ... (the order
// flips every round): each round times one batch of A and one batch of B, so
// both sides of a ratio see the same machine state. Every side is warmed up
// once before the rounds. The raw per-round times are printed; the ratios,
// their spread and the self-checks are worked out by benchmarks/bookkeeping.py.
// One JSON object per line.
//
//   bench_core <arm.urdf> <name> [--locked j1,j2] [--armature a] [--mujoco arm.urdf]
//              [--rounds R] [--batch B] [--latency N] [--pair "side A" "side B"]... [--list]
//
// --batch: calls (or control steps) per batch, default 50; --rounds default 301.
//
// --mujoco names a URDF for MuJoCo (the same arm, without meshes); it is
// loaded here, so mj_step is timed in this process, in C, like gtc's loop.
#include <gtc/adaptive.hpp>
#include <gtc/controller.hpp>
#include <gtc/dynamics.hpp>
#include <gtc/plant.hpp>
#include <gtc/regressor.hpp>
#include <gtc/robot.hpp>
#include <gtc/rollout.hpp>
#include <gtc/task_controller.hpp>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#ifdef GTC_BENCH_MUJOCO
#include <mujoco/mujoco.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::MatrixXd;
using Eigen::VectorXd;

volatile double sink = 0;

// one side of a pair: `batch` does `units` units of work (calls or control
// steps); `check` says what went wrong in the last batch ("" when nothing)
struct Side {
  int units = 1;
  std::function<void()> batch;
  std::function<std::string()> check = [] { return std::string(); };
};

double timeBatch(const Side& side) {
  const auto t0 = Clock::now();
  side.batch();
  return std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / side.units;
}

std::string jsonList(const std::vector<double>& v) {
  std::ostringstream os;
  os << "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v[i]);
    os << (i ? ", " : "") << buf;
  }
  os << "]";
  return os.str();
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// A B, B A, ... over `rounds` rounds after one warm-up batch of each
void runPair(const std::string& robot, const std::string& a, const Side& A, const std::string& b,
             const Side& B, int rounds) {
  timeBatch(A);
  timeBatch(B);
  std::vector<double> ta(rounds), tb(rounds);
  std::string check;
  for (int r = 0; r < rounds; ++r) {
    if (r % 2 == 0) {
      ta[r] = timeBatch(A);
      tb[r] = timeBatch(B);
    } else {
      tb[r] = timeBatch(B);
      ta[r] = timeBatch(A);
    }
    if (check.empty()) check = A.check();
    if (check.empty()) check = B.check();
  }
  std::printf("{\"kind\": \"pair\", \"robot\": %s, \"a\": %s, \"b\": %s, \"unit\": \"ns\", "
              "\"a_units\": %d, \"b_units\": %d, \"check\": %s, \"a_samples\": %s, "
              "\"b_samples\": %s}\n",
              jsonString(robot).c_str(), jsonString(a).c_str(), jsonString(b).c_str(), A.units,
              B.units, jsonString(check).c_str(), jsonList(ta).c_str(), jsonList(tb).c_str());
  std::fflush(stdout);
}

const char* integratorName(gtc::Integrator i) {
  return i == gtc::Integrator::kRK4 ? "RK4" : "Euler";
}
const char* fdName(gtc::ForwardDynamics f) {
  return f == gtc::ForwardDynamics::kABA ? "aba" : "cholesky";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: %s <arm.urdf> <name> [--locked a,b] [--armature x] [--mujoco arm.urdf] "
                 "[--rounds R] [--batch B] [--latency N] [--pair A B]... [--list]\n",
                 argv[0]);
    return 2;
  }
  gtc::RobotOptions options;
  int rounds = 301, latency_calls = 0, batch_calls = 50;
  double armature = 0.0;
  bool list = false;
  std::string mujoco_urdf;
  std::vector<std::pair<std::string, std::string>> pairs;
  for (int i = 3; i < argc; ++i) {
    const auto arg = [&](const char* flag) { return !std::strcmp(argv[i], flag) && i + 1 < argc; };
    if (arg("--locked")) {
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) options.locked_joints.push_back(item);
    } else if (arg("--armature")) {
      armature = std::stod(argv[++i]);
    } else if (arg("--rounds")) {
      rounds = std::stoi(argv[++i]);
    } else if (arg("--batch")) {
      batch_calls = std::stoi(argv[++i]);
    } else if (arg("--latency")) {
      latency_calls = std::stoi(argv[++i]);
    } else if (arg("--mujoco")) {
      mujoco_urdf = argv[++i];
    } else if (!std::strcmp(argv[i], "--pair") && i + 2 < argc) {
      pairs.emplace_back(argv[i + 1], argv[i + 2]);
      i += 2;
    } else if (!std::strcmp(argv[i], "--list")) {
      list = true;
    } else {
      std::fprintf(stderr, "unknown or incomplete argument: %s\n", argv[i]);
      return 2;
    }
  }
  if (rounds < 1 || batch_calls < 1) {
    std::fprintf(stderr, "--rounds, --batch: expected >= 1, got %d, %d\n", rounds, batch_calls);
    return 2;
  }
  if (armature > 0) options.armature = VectorXd::Constant(1, armature);
  const gtc::Robot robot = gtc::Robot::fromUrdfFile(argv[1], options);
  const std::string name = argv[2];
  const pinocchio::Model& model = robot.model();
  pinocchio::Data data(model);
  const int n = robot.nv();

  // one random state; tau is the torque of a random acceleration there
  std::mt19937 gen{42};
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VectorXd q(n), qd(n), q_des(n), qd_des(n), qdd_des(n), qdd(n);
  for (int i = 0; i < n; ++i) {
    q[i] = 0.5 * u(gen);
    qd[i] = u(gen);
    q_des[i] = q[i] + 0.01 * u(gen);
    qd_des[i] = u(gen);
    qdd_des[i] = u(gen);
  }
  VectorXd tau = pinocchio::rnea(model, data, q, qd, qdd_des);
  const VectorXd K = VectorXd::Constant(n, 500.0), Omega = VectorXd::Constant(n, 30.0),
                 H = VectorXd::Constant(n, 10.0);
  gtc::TrackingController ctrl(robot, {K, Omega, gtc::Damping::diag(H)});
  gtc::Workspace ws(robot);
  // a batch lasts about 0.1 ms: short against the scheduler's time slices, so
  // that few rounds see a side preempted on a loaded machine
  const int calls = batch_calls;  // calls per batch
  const int steps = batch_calls;  // control steps per rollout batch

  std::map<std::string, Side> sides;
  auto callSide = [&](const std::string& key, std::function<void()> f) {
    sides[key] = Side{calls, [f, calls = calls] {
                        for (int c = 0; c < calls; ++c) f();
                      }};
  };

  // single calls: the floor, the tick, the naive tick, forward dynamics
  callSide("pinocchio::rnea", [&] { sink += pinocchio::rnea(model, data, q, qd, qdd_des)[0]; });
  callSide("pinocchio::aba", [&] { sink += pinocchio::aba(model, data, q, qd, tau)[0]; });
  callSide("gtc::forwardDynamics (aba)", [&] {
    gtc::forwardDynamics(robot, ws, q, qd, tau, qdd);
    sink += qdd[0];
  });
  callSide("gtc::forwardDynamicsCholesky", [&] {
    gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau, qdd);
    sink += qdd[0];
  });
  callSide("gtc::passivityTorque", [&] {
    gtc::passivityTorque(robot, ws, q, qd, qd_des, qdd_des, qdd);
    sink += qdd[0];
  });
  VectorXd tau_ctrl(n);
  callSide("GTC tick", [&] {
    ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau_ctrl);
    sink += tau_ctrl[0];
  });
  VectorXd q_err(n), qd_ref(n), qdd_ref(n), s(n), g(n);
  MatrixXd C(n, n);
  callSide("naive GTC tick (crba + coriolis + gravity)", [&] {
    q_err = q - q_des;
    qd_ref = qd_des - Omega.cwiseProduct(q_err);
    qdd_ref = qdd_des - Omega.cwiseProduct(qd - qd_des);
    s = qd - qd_ref;
    pinocchio::crba(model, data, q);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose();
    C = pinocchio::computeCoriolisMatrix(model, data, q, qd);
    g = pinocchio::computeGeneralizedGravity(model, data, q);
    tau_ctrl.noalias() = data.M * qdd_ref;
    tau_ctrl.noalias() += C * qd_ref;
    tau_ctrl += g - K.cwiseProduct(q_err) - H.cwiseProduct(s);
    sink += tau_ctrl[0];
  });

  // the task-space tick (pose + joints to make the task square; position only for 3 joints)
  gtc::TaskSpec task;
  task.frame = robot.eeFrame();
  task.orientation = n >= 6;
  for (int j = 0; task.size() < n; ++j) task.joints.push_back(j);
  gtc::TaskTrackingController tctrl(
      robot, task, {VectorXd::Constant(n, 500.0), VectorXd::Constant(n, 20.0), VectorXd::Constant(n, 10.0)});
  tctrl.taskState(q, qd);
  const VectorXd x_des = tctrl.internals().x, zero = VectorXd::Zero(n);
  callSide("task-space tick (34)", [&] {
    tctrl.torque(q, qd, x_des, zero, zero, tau_ctrl);
    sink += tau_ctrl[0];
  });

  // the passivity regressor Y(q, qd, qd_ref, qdd_ref) against Pinocchio's RNEA
  // regressor: one call, and the three-call polarization that gives the same Y
  const int N = gtc::numBodies(robot);
  gtc::RegressorWorkspace rws(robot);
  MatrixXd Y(n, 10 * N), Y3(n, 10 * N);
  const VectorXd v_plus = (qd + qd_des) / 2, v_minus = (qd - qd_des) / 2;
  callSide("gtc::passivityRegressor", [&] {
    gtc::passivityRegressor(robot, rws, q, qd, qd_des, qdd_des, Y);
    sink += Y(0, 0);
  });
  callSide("pinocchio::computeJointTorqueRegressor", [&] {
    sink += pinocchio::computeJointTorqueRegressor(model, data, q, qd, qdd_des)(0, 0);
  });
  callSide("three-call polarization of computeJointTorqueRegressor", [&] {
    Y3 = pinocchio::computeJointTorqueRegressor(model, data, q, v_plus, qdd_des);
    Y3 -= pinocchio::computeJointTorqueRegressor(model, data, q, v_minus, zero);
    Y3 += pinocchio::computeJointTorqueRegressor(model, data, q, zero, zero);
    sink += Y3(0, 0);
  });

  // the adaptive tick (torque + one adaptation step) with the GTC tick's gains;
  // small adaptation gains keep the estimate bounded over the rounds at a fixed state
  gtc::RegressorColumns with_armature;
  with_armature.armature = true;
  VectorXd theta0 = gtc::inertialParameters(robot, with_armature);
  theta0.head(10 * N) = gtc::nearestPhysical(theta0.head(10 * N), 1e-5);  // the natural law starts in the cone
  gtc::AdaptationOptions gradient;
  gradient.Gamma = MatrixXd::Identity(10 * N, 10 * N) * 1e-6;
  gtc::AdaptationOptions natural;
  natural.law = gtc::AdaptationLaw::kNatural;
  natural.gamma = VectorXd::Constant(1, 1e6);
  gtc::AdaptationOptions last_body = natural;  // only the last body (a payload link) adapts
  last_body.adapted.emplace();
  for (int i = 10 * (N - 1); i < 10 * N; ++i) last_body.adapted->push_back(i);
  std::vector<std::unique_ptr<gtc::AdaptiveController>> adaptive;
  for (const auto& [label, o] : {std::pair<std::string, gtc::AdaptationOptions>{"adaptive tick (gradient)", gradient},
                                 {"adaptive tick (natural)", natural},
                                 {"adaptive tick (natural, last body)", last_body}}) {
    adaptive.push_back(std::make_unique<gtc::AdaptiveController>(robot, ctrl.gains(), o, theta0));
    gtc::AdaptiveController* a = adaptive.back().get();
    callSide(label, [&, a] {
      a->torque(q, qd, q_des, qd_des, qdd_des, tau_ctrl);
      sink += tau_ctrl[0];
    });
    sides[label].check = [a] {
      return a->parameters().allFinite() ? std::string() : std::string("the adaptive estimate diverged");
    };
  }
  // the adaptive tick's part on the recursive passes: Y theta_hat and Y^T s in one
  // call, at the tick's reference velocity and acceleration and sliding variable
  const VectorXd a_qd_ref = qd_des - Omega.cwiseProduct(q - q_des),
                 a_qdd_ref = qdd_des - Omega.cwiseProduct(qd - qd_des), a_s = qd - a_qd_ref;
  VectorXd a_yts(theta0.size());
  callSide("gtc::passivityRegressorProducts", [&] {
    gtc::passivityRegressorProducts(robot, rws, q, qd, a_qd_ref, a_qdd_ref, theta0, a_s, tau_ctrl, a_yts,
                                    with_armature);
    sink += a_yts[0];
  });

  // floors of one control step: the tick and the plant's forward dynamics
  // (1 evaluation for semi-implicit Euler, 4 for RK4), nothing else
  for (const gtc::ForwardDynamics fd : {gtc::ForwardDynamics::kABA, gtc::ForwardDynamics::kCholesky})
    for (const int evals : {1, 4}) {
      const std::string key = std::string("floor: GTC tick + ") + std::to_string(evals) + " FD (" +
                              fdName(fd) + ")";
      callSide(key, [&, fd, evals] {
        ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau_ctrl);
        for (int e = 0; e < evals; ++e) {
          if (fd == gtc::ForwardDynamics::kABA)
            gtc::forwardDynamics(robot, ws, q, qd, tau_ctrl, qdd);
          else
            gtc::forwardDynamicsCholesky(robot, ws, q, qd, tau_ctrl, qdd);
        }
        sink += qdd[0];
      });
      // the plant's default method under a name of its own
      if (fd == gtc::PlantOptions{}.forward_dynamics)
        sides[std::string("floor: GTC tick + ") + std::to_string(evals) + " FD"] = sides[key];
    }

  // rollouts: 1 kHz control, `steps` ticks of a swing on every joint, the
  // full log (no V: that costs a CRBA per tick and is an analysis option)
  gtc::RowMatrix qr(steps, n), qdr(steps, n), qddr(steps, n), ext = gtc::RowMatrix::Zero(steps, n);
  for (int k = 0; k < steps; ++k)
    for (int i = 0; i < n; ++i) {
      const double w = 2 * M_PI * 0.5, t = k * 1e-3;
      qr(k, i) = 0.2 * std::sin(w * t);
      qdr(k, i) = 0.2 * w * std::cos(w * t);
      qddr(k, i) = -0.2 * w * w * std::sin(w * t);
    }
  const VectorXd q0 = qr.row(0).transpose(), qd0 = qdr.row(0).transpose();
  std::vector<std::unique_ptr<gtc::Plant>> plants;
  std::vector<std::unique_ptr<gtc::RolloutLog>> logs;
  gtc::RolloutOptions ro;
  ro.log_lyapunov = false;
  const gtc::PlantOptions defaults;
  for (const gtc::Integrator integ : {gtc::Integrator::kSemiImplicitEuler, gtc::Integrator::kRK4})
    for (const gtc::ForwardDynamics fd : {gtc::ForwardDynamics::kABA, gtc::ForwardDynamics::kCholesky}) {
      gtc::PlantOptions po;
      po.integrator = integ;
      po.forward_dynamics = fd;
      plants.push_back(std::make_unique<gtc::Plant>(robot, po));
      logs.push_back(std::make_unique<gtc::RolloutLog>(steps, n));
      gtc::Plant* plant = plants.back().get();
      gtc::RolloutLog* log = logs.back().get();
      Side side;
      side.units = steps;
      side.batch = [&, plant, log] {
        plant->reset(q0, qd0);
        gtc::rollout(*plant, ctrl, nullptr, qr, qdr, qddr, ext, ro, *log);
      };
      side.check = [log] {
        if (log->failure == gtc::Failure::kNone && log->ticks == log->q.rows()) return std::string();
        return std::string("the gtc rollout stopped: ") + gtc::toString(log->failure);
      };
      const std::string key = std::string("gtc rollout (") + integratorName(integ) + ", " + fdName(fd) + ")";
      sides[key] = side;
      // the plant's default forward dynamics under a name of its own
      if (fd == defaults.forward_dynamics)
        sides[std::string("gtc rollout (") + integratorName(integ) + ")"] = side;
    }

#ifdef GTC_BENCH_MUJOCO
  // MuJoCo on the same arm: armature as gtc's, no joint damping, no limits,
  // Euler (semi-implicit, like gtc's) or RK4 at the same 1 ms step
  mjModel* mj = nullptr;
  mjData* md = nullptr;
  std::string same_arm;
  if (!mujoco_urdf.empty()) {
    char error[1000] = "";
    mj = mj_loadXML(mujoco_urdf.c_str(), nullptr, error, sizeof error);
    if (!mj) {
      std::fprintf(stderr, "MuJoCo could not load %s: %s\n", mujoco_urdf.c_str(), error);
      return 2;
    }
    md = mj_makeData(mj);
    mj->opt.timestep = 1e-3;
    for (int i = 0; i < mj->njnt; ++i) mj->jnt_limited[i] = 0;
    for (int i = 0; i < mj->nv; ++i) mj->dof_damping[i] = 0.0;
    // the same joints, the same armature, the same accelerations at one state
    if (mj->nv != n) {
      same_arm = "MuJoCo's model has " + std::to_string(mj->nv) + " joints, gtc's " + std::to_string(n);
    } else {
      for (int i = 0; i < n; ++i) {
        const char* jn = mj_id2name(mj, mjOBJ_JOINT, i);
        if (!jn || robot.jointNames()[i] != jn) same_arm = "MuJoCo's joint order differs from gtc's";
        mj->dof_armature[i] = model.armature[i];
        md->qpos[i] = q[i];
        md->qvel[i] = qd[i];
        md->qfrc_applied[i] = tau[i];
      }
      mj_forward(mj, md);
      gtc::forwardDynamics(robot, ws, q, qd, tau, qdd);
      const double err = (Eigen::Map<const VectorXd>(md->qacc, n) - qdd).norm() / qdd.norm();
      std::printf("{\"kind\": \"same_arm\", \"robot\": %s, \"qacc_relative_difference\": %.3g}\n",
                  jsonString(name).c_str(), err);
      if (err > 1e-6) same_arm = "MuJoCo's qacc differs from gtc's by " + std::to_string(err) + " (relative)";
    }
  }
  auto mujocoSide = [&](int integrator, bool with_tick) {
    Side side;
    side.units = steps;
    side.batch = [&, integrator, with_tick] {
      mj->opt.integrator = integrator;
      md->time = 0.0;
      for (int i = 0; i < n; ++i) {
        md->qpos[i] = q0[i];
        md->qvel[i] = qd0[i];
        md->qfrc_applied[i] = 0.0;
      }
      Eigen::Map<const VectorXd> mq(md->qpos, n), mqd(md->qvel, n);
      Eigen::Map<VectorXd> mtau(md->qfrc_applied, n);
      for (int k = 0; k < steps; ++k) {
        if (with_tick)
          ctrl.torque(mq, mqd, qr.row(k).transpose(), qdr.row(k).transpose(),
                      qddr.row(k).transpose(), mtau);
        mj_step(mj, md);
      }
    };
    side.check = [&] {
      if (!same_arm.empty()) return same_arm;
      for (int i = 0; i < n; ++i)
        if (!std::isfinite(md->qpos[i]) || !std::isfinite(md->qvel[i]))
          return std::string("MuJoCo's state became non-finite");
      return std::string();
    };
    return side;
  };
  if (mj) {
    // MuJoCo's forward dynamics alone, at the state of the single calls
    Side forward;
    forward.units = calls;
    forward.batch = [&] {
      for (int i = 0; i < n; ++i) {
        md->qpos[i] = q[i];
        md->qvel[i] = qd[i];
        md->qfrc_applied[i] = tau[i];
      }
      for (int c = 0; c < calls; ++c) mj_forward(mj, md);
      sink += md->qacc[0];
    };
    forward.check = [&] { return same_arm; };
    sides["mj_forward"] = forward;
    sides["mj_step (Euler)"] = mujocoSide(mjINT_EULER, false);
    sides["mj_step (RK4)"] = mujocoSide(mjINT_RK4, false);
    sides["mj_step (Euler) + GTC tick"] = mujocoSide(mjINT_EULER, true);
  }
#else
  if (!mujoco_urdf.empty())
    std::fprintf(stderr, "bench_core was built without MuJoCo (no mujoco wheel at configure time)\n");
#endif

  if (list) {
    for (const auto& kv : sides) std::printf("%s\n", kv.first.c_str());
    return 0;
  }
  for (const auto& p : pairs) {
    const auto a = sides.find(p.first), b = sides.find(p.second);
    if (a == sides.end() || b == sides.end()) {
      std::fprintf(stderr, "unknown side: %s (bench_core <urdf> <name> --list names them)\n",
                   (a == sides.end() ? p.first : p.second).c_str());
      return 2;
    }
    runPair(name, p.first, a->second, p.second, b->second, rounds);
  }

  // latency percentiles of single ticks, heap allocations counted
  if (latency_calls > 0) {
    const int N = latency_calls;
    std::vector<float> lat(N);
    for (int k = 0; k < 1000; ++k) ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau_ctrl);
    long allocs = 0;
    {
      gtc_alloc::Guard guard;
      for (int k = 0; k < N; ++k) {
        q[k % n] += 1e-7;
        const auto t0 = Clock::now();
        ctrl.torque(q, qd, q_des, qd_des, qdd_des, tau_ctrl);
        lat[k] = static_cast<float>(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
      }
      allocs = guard.count();
    }
    std::sort(lat.begin(), lat.end());
    std::printf("{\"kind\": \"latency\", \"robot\": %s, \"name\": \"GTC tick\", \"calls\": %d, "
                "\"p50_ns\": %.0f, \"p99_ns\": %.0f, \"p999_ns\": %.0f, \"max_ns\": %.0f, "
                "\"allocations\": %ld}\n",
                jsonString(name).c_str(), N, lat[N / 2], lat[N * 99 / 100], lat[N * 999 / 1000],
                lat[N - 1], allocs);
  }
#ifdef GTC_BENCH_MUJOCO
  if (md) mj_deleteData(md);
  if (mj) mj_deleteModel(mj);
#endif
  return sink == 12345.678 ? 1 : 0;
}
