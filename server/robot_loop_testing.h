// For the robot loop's in-process tests: waits on the loop's own clock. The tests bound what they
// wait for in the loop's simulated (or robot) time; wall time only backs that up with a safety
// net against a loop that stopped.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "robot_loop.h"

namespace semnav::server::testing {

// The wall-clock safety net: over 100x what the longest wait took on a loaded 2-core machine
// (the unpaced go_to into the lab, 27 s of simulated time, in 3 s). Hitting it means the loop
// hangs, not that it is slow.
inline constexpr std::chrono::minutes kHangTimeout{10};

// Waits until the loop's clock passes `t` (the clock advancing is the progress waited for, so
// only the safety net bounds it); fails the test if it does not get there.
inline void WaitSimTime(const RobotLoop& loop, double t) {
  const auto deadline = std::chrono::steady_clock::now() + kHangTimeout;
  while (loop.Snapshot()->sim_time < t && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_GE(loop.Snapshot()->sim_time, t)
      << "the loop's clock did not reach " << t << " s within the wall-clock safety net ("
      << std::chrono::minutes(kHangTimeout).count() << " min): the loop hangs";
}

}  // namespace semnav::server::testing
