// How an iterative solver ended, for every solver's summary (the shape of
// Ceres' TerminationType, simplified): a solver that found no usable
// solution returns an error Status (NotConverged) instead of a summary.
#pragma once

#include <string_view>

namespace mocap {

enum class Termination {
  kConverged,       // met its tolerance
  kIterationLimit,  // stopped at its iteration limit; the solution is usable
};

constexpr std::string_view TerminationName(Termination termination) {
  return termination == Termination::kConverged ? "converged" : "iteration limit";
}

}  // namespace mocap
