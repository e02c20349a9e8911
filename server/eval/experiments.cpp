#include "eval/experiment.h"

namespace semnav::eval {

const std::vector<Experiment>& Experiments() {
  static const std::vector<Experiment> kAll = {
      {"smoke",
       "drive the simulated robot along a scripted path for 60 s of sim time; report sim speed "
       "(x real time) and the final odometry pose error against truth",
       RunSmoke},
  };
  return kAll;
}

}  // namespace semnav::eval
