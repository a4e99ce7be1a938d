// The motion database: one SQLite file holding the training motions (body
// part trajectories, labels, source), and everything built from them
// (segments with their symbols, primitives with medoids, transition graphs,
// per-reference symbol counts and the options used). Versioned schema; every
// write is one transaction, so an interrupted write leaves the previous
// content intact.
#pragma once

#include <filesystem>
#include <vector>

#include "mocap/core/analysis/motion_library.h"
#include "mocap/core/status.h"

namespace mocap::analysis {

inline constexpr int kMotionDatabaseSchemaVersion = 1;

// The motions stored in the database (empty if the file does not exist).
// Error if the file is not a motion database of this schema version.
Result<std::vector<MotionTrajectories>> LoadDatabaseMotions(const std::filesystem::path& path);

// The whole library. Error if the file does not exist, is not a motion
// database of this schema version, or holds no built library.
Result<MotionLibrary> LoadMotionLibrary(const std::filesystem::path& path);

// Replaces the database content with `library`, creating the file if needed.
Status SaveMotionLibrary(const std::filesystem::path& path, const MotionLibrary& library);

}  // namespace mocap::analysis
