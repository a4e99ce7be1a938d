// Checks the module table of STYLE.md: which module may include (and link)
// which. A forbidden include or link fails this test, naming file:line.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const std::map<std::string, std::set<std::string>>& AllowedModules() {
  static const std::map<std::string, std::set<std::string>> kAllowed = {
      {"core", {}},
      {"calib", {"core"}},
      {"capture", {"core"}},
      {"reconstruct", {"core", "calib"}},
      {"simulators", {"core", "calib", "capture"}},
      // apps/live (mocap::live, the console's server and station, and
      // mocap::live_streams, its OSC and ZeroMQ outputs) is a part of apps:
      // the command line's wiring, with libraries of its own so it can be
      // tested.
      {"apps", {"core", "calib", "capture", "reconstruct", "simulators", "live", "live_streams"}},
  };
  return kAllowed;
}

// Headers that must stay out of public headers (STYLE.md).
const std::vector<std::string>& PlatformHeaders() {
  static const std::vector<std::string> kHeaders = {"linux/videodev2.h", "libusb.h",
                                                    "libusb-1.0/libusb.h", "ceres/ceres.h"};
  return kHeaders;
}

// Violations in one file's text: "path:line: message".
std::vector<std::string> CheckSource(const std::string& module, const std::string& path,
                                     const std::string& text, bool public_header) {
  static const std::regex kInclude(R"(^\s*#\s*include\s*[<"]([^>"]+)[>"])");
  static const std::regex kOurs(R"(^mocap/(\w+)/)");
  std::vector<std::string> violations;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    std::smatch include;
    if (!std::regex_search(line, include, kInclude)) continue;
    const std::string header = include[1];
    std::smatch ours;
    if (std::regex_search(header, ours, kOurs)) {
      const std::string used = ours[1];
      const auto& allowed = AllowedModules().at(module);
      if (used != module && allowed.count(used) == 0) {
        violations.push_back(path + ":" + std::to_string(number) + ": module '" + module +
                             "' may not include '" + header + "'");
      } else if (used != module && header.find("/internal/") != std::string::npos) {
        // A module's internal/ headers are its own (and its tests'), as
        // libcamera keeps its internal headers from applications.
        violations.push_back(path + ":" + std::to_string(number) + ": module '" + module +
                             "' may not include '" + header + "', internal to module '" + used +
                             "'");
      }
    }
    if (public_header) {
      for (const std::string& platform : PlatformHeaders()) {
        if (header == platform) {
          violations.push_back(path + ":" + std::to_string(number) + ": public header includes " +
                               platform + " (keep it in .cc files)");
        }
      }
    }
  }
  return violations;
}

// Violations in a module's CMakeLists.txt: links to mocap:: targets it may not use.
std::vector<std::string> CheckCMake(const std::string& module, const std::string& path,
                                    const std::string& text) {
  static const std::regex kTarget(R"(mocap::(\w+))");
  std::vector<std::string> violations;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string code = line.substr(0, line.find('#'));
    for (std::sregex_iterator it(code.begin(), code.end(), kTarget), end; it != end; ++it) {
      const std::string used = (*it)[1];
      if (used != module && AllowedModules().at(module).count(used) == 0) {
        violations.push_back(path + ":" + std::to_string(number) + ": module '" + module +
                             "' may not link mocap::" + used);
      }
    }
  }
  return violations;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ModuleIncludesTest, CheckerFlagsForbiddenIncludes) {
  const std::string text =
      "#include <vector>\n#include \"mocap/core/status.h\"\n#include \"mocap/calib/camera.h\"\n";
  EXPECT_TRUE(CheckSource("calib", "a.cc", text, false).empty());
  const auto violations = CheckSource("capture", "capture/src/a.cc", text, false);
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_THAT(violations[0], ::testing::HasSubstr("capture/src/a.cc:3:"));
  EXPECT_EQ(CheckSource("core", "b.h", "#include <mocap/apps/x.h>\n", false).size(), 1u);
  EXPECT_EQ(CheckSource("capture", "c.h", "#include <linux/videodev2.h>\n", true).size(), 1u);
  EXPECT_TRUE(CheckSource("capture", "c.cc", "#include <linux/videodev2.h>\n", false).empty());
  EXPECT_EQ(CheckCMake("core", "core/CMakeLists.txt", "DEPS mocap::calib  # x\n").size(), 1u);
  EXPECT_TRUE(CheckCMake("core", "core/CMakeLists.txt", "# mocap::calib later\n").empty());
  // internal/ is the module's own.
  const std::string internal = "#include \"mocap/capture/internal/spsc_queue.h\"\n";
  EXPECT_TRUE(CheckSource("capture", "capture/src/pipeline.cc", internal, false).empty());
  const auto leaked = CheckSource("simulators", "simulators/src/a.cc", internal, false);
  ASSERT_EQ(leaked.size(), 1u);
  EXPECT_THAT(leaked[0], ::testing::HasSubstr("simulators/src/a.cc:1:"));
  EXPECT_THAT(leaked[0], ::testing::HasSubstr("internal to module 'capture'"));
  EXPECT_EQ(CheckSource("apps", "apps/src/b.cc", internal, false).size(), 1u);
}

TEST(ModuleIncludesTest, SourceTreeFollowsTheModuleTable) {
  const fs::path root = MOCAP_SOURCE_DIR;
  std::vector<std::string> violations;
  int files = 0;
  for (const auto& [module, allowed] : AllowedModules()) {
    const fs::path dir = root / module;
    ASSERT_TRUE(fs::is_directory(dir)) << dir;
    const fs::path cmake = dir / "CMakeLists.txt";
    ASSERT_TRUE(fs::exists(cmake)) << cmake;
    for (auto& v : CheckCMake(module, fs::relative(cmake, root).string(), ReadAll(cmake))) {
      violations.push_back(v);
    }
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".h" && ext != ".cc")) continue;
      ++files;
      const std::string rel = fs::relative(entry.path(), root).string();
      const bool public_header = ext == ".h" && rel.find("/include/") != std::string::npos;
      for (auto& v : CheckSource(module, rel, ReadAll(entry.path()), public_header)) {
        violations.push_back(v);
      }
    }
  }
  EXPECT_GT(files, 10);
  EXPECT_THAT(violations, ::testing::IsEmpty());
}

}  // namespace
