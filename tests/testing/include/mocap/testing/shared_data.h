// Access to the real files in ../shared/data. Tests read them in place and
// skip, saying why, when the folder is absent.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

namespace mocap::testing {

// $MOCAP_SHARED_DIR/data/<relative>, or nullopt if it does not exist.
std::optional<std::filesystem::path> SharedDataFile(const std::string& relative);

}  // namespace mocap::testing

// Sets `var` to the path of shared data file `relative`, or skips the test.
#define MOCAP_SHARED_DATA_OR_SKIP(var, relative)                          \
  const auto var##_opt = ::mocap::testing::SharedDataFile(relative);      \
  if (!var##_opt) {                                                       \
    GTEST_SKIP() << "shared data file " << (relative)                     \
                 << " not found (set MOCAP_SHARED_DIR to ../shared)";     \
  }                                                                       \
  const std::filesystem::path var = *var##_opt
