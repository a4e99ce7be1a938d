// The JSON documents of `mocap reconstruct --json` and `mocap evaluate
// reconstruction --json` (docs/cli.md).
#pragma once

#include <nlohmann/json.hpp>

#include "mocap/reconstruct/evaluation.h"
#include "mocap/reconstruct/reconstruction.h"

namespace mocap::apps {

nlohmann::json SummaryJson(const reconstruct::ReconstructionSummary& s);
nlohmann::json EvaluationJson(const reconstruct::ReconstructionEvaluation& e);

}  // namespace mocap::apps
