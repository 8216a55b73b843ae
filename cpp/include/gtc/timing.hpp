// Wall-clock timing of the dynamics calls, for `gtc info` and the benchmarks.
// Not part of the real-time API.
#pragma once

#include "gtc/robot.hpp"

#include <cstdint>

namespace gtc {

// median time of one call [ns] over `samples` batches of `calls` calls each,
// at one random state within the position limits (seeded)
struct DynamicsTiming {
  double mass_matrix = 0;
  double coriolis_matrix = 0;
  double gravity = 0;
  double rnea = 0;              // Pinocchio's RNEA, M qdd + C qd + g
  double passivity_torque = 0;  // M qdd_ref + C qd_ref + g, one pass
  double gtc_torque = 0;        // one TrackingController::torque call (diagonal H)
};

DynamicsTiming timeDynamics(const Robot& robot, int calls, int samples, std::uint32_t seed = 0);

}  // namespace gtc
