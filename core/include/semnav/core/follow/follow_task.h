// The "follow" task: follows one tracked person with the PersonFollower planner (paper §4.1).
// Target: the given track id, or the confirmed track nearest in front of the robot at Start().
// When the target's track disappears, the task stops and waits up to `lost_timeout` for a track to
// reappear near where the person was predicted to be (re-initialized tracking) and adopts it;
// otherwise it aborts with reason "target lost".
#pragma once

#include <optional>
#include <string>

#include "semnav/core/follow/follower.h"
#include "semnav/core/tasks/task.h"

namespace semnav::follow {

struct FollowTaskOptions {
  std::optional<int> target_id;   // track to follow; default: nearest confirmed track in front
  double lost_timeout = 2.0;      // s, target absent this long -> abort "target lost"
  double start_max_distance = 4.0;   // m, farthest a default target may be at Start()
  double start_half_angle = 1.4;     // rad, default target within +-this of the robot heading
  double reacquire_radius = 1.0;     // m, a new track this close to the predicted target is it
  FollowerOptions follower;

  Status Validate() const;
};

class FollowTask : public tasks::Task {
 public:
  // `options` must be valid (see Create).
  explicit FollowTask(const FollowTaskOptions& options = {});
  static Result<std::unique_ptr<FollowTask>> Create(const FollowTaskOptions& options);

  std::string type() const override { return "follow"; }
  // kFailedPrecondition when no person to follow is tracked (or the given id is not).
  Status Start(const tasks::TickContext& ctx) override;
  tasks::TaskStep Tick(const tasks::TickContext& ctx) override;
  tasks::TaskFeedback Feedback() const override { return feedback_; }
  void OnCancel() override {}

  int target_id() const { return target_id_; }
  int reacquisitions() const { return reacquisitions_; }  // times the target track was replaced
  const FollowPlan& last_plan() const { return plan_; }

 private:
  const people::Track* FindTarget(const tasks::TickContext& ctx) const;

  FollowTaskOptions options_;
  PersonFollower follower_;
  int target_id_ = -1;
  people::Track last_target_;   // last seen state of the target
  double last_seen_ = 0.0;      // s
  double heading_ = 0.0;        // rad, person heading kept while they stand
  int reacquisitions_ = 0;
  FollowPlan plan_;
  tasks::TaskFeedback feedback_;
};

}  // namespace semnav::follow
