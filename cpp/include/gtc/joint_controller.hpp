// The interface every joint-space controller offers the rollout engine.
#pragma once

#include "gtc/dynamics.hpp"

namespace gtc {

class JointController {
 public:
  virtual ~JointController() = default;
  // the torque [Nm], (nv,), for the measured state and the desired trajectory
  // sample; noexcept and allocation-free in every implementation
  virtual Status torque(const VectorIn& q, const VectorIn& qd, const VectorIn& q_des,
                        const VectorIn& qd_des, const VectorIn& qdd_des,
                        VectorOut tau) noexcept = 0;
  virtual const Robot& robot() const noexcept = 0;
  // true: the desired references are joint positions (the rollout checks the
  // joint error against max_error); false: task coordinates
  virtual bool jointSpace() const noexcept { return true; }
};

}  // namespace gtc
