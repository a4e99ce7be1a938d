#include "mocap/reconstruct/rigid_body.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>

#include "mocap/core/rigid_transform.h"

namespace mocap::reconstruct {
namespace {

RigidBodyDefinition Body(std::string name, std::vector<Eigen::Vector3d> markers) {
  return {std::move(name), std::move(markers)};
}

// Asymmetric, non-planar: all six distances differ.
RigidBodyDefinition Drone() {
  return Body("drone", {{0, 0, 0}, {0.15, 0, 0.02}, {0.02, 0.11, 0.01}, {-0.07, 0.2, 0.04}});
}

TEST(RigidBodyFile, RoundTripsThroughYaml) {
  RigidBodySet set;
  set.bodies = {Drone(), Body("tool.1", {{0, 0, 0}, {0.1, 0, 0}, {0, 0.05, 0}})};
  const std::string text = FormatRigidBodies(set);
  auto read = ParseRigidBodies(text, "rb.yaml");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->bodies.size(), 2u);
  EXPECT_EQ(read->bodies[1].name, "tool.1");
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t m = 0; m < set.bodies[b].markers_in_body_m.size(); ++m) {
      EXPECT_LT((read->bodies[b].markers_in_body_m[m] - set.bodies[b].markers_in_body_m[m]).norm(),
                1e-6);
    }
  }
  EXPECT_EQ(read->Find("tool.1"), 1);
  EXPECT_EQ(read->Find("none"), -1);
}

void ExpectError(const std::string& text, const std::string& fragment) {
  auto read = ParseRigidBodies(text, "rb.yaml");
  ASSERT_FALSE(read.ok()) << text;
  EXPECT_NE(read.status().message().find(fragment), std::string::npos) << read.status().ToString();
  EXPECT_NE(read.status().message().find("rb.yaml:"), std::string::npos)
      << read.status().ToString();
}

TEST(RigidBodyFile, BadFilesNameTheLineAndTheProblem) {
  ExpectError("rigid_bodies: [", "invalid YAML");
  ExpectError("[1, 2]", "expected a YAML mapping");
  ExpectError("other: 1\n", "missing 'rigid_bodies'");
  ExpectError("rigid_bodies:\n  - markers_mm: [[0,0,0],[1,0,0],[0,1,0]]\n", "missing 'name'");
  ExpectError("rigid_bodies:\n  - name: a b\n    markers_mm: [[0,0,0],[10,0,0],[0,10,0]]\n",
              "only letters");
  ExpectError("rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[10,0,0]]\n", "2 markers");
  ExpectError("rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[10,0,0],[0,x,0]]\n",
              "must be numbers");
  ExpectError("rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[10,0,0],[0,0]]\n",
              "expected [x, y, z]");
  ExpectError("rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[1,0,0],[0,50,0]]\n",
              "1.0 mm apart");
  ExpectError(
      "rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[10,0,0],[0,10,0]]\n"
      "  - name: a\n    markers_mm: [[0,0,0],[10,0,0],[0,20,0]]\n",
      "defined twice");
  auto line = ParseRigidBodies(
      "rigid_bodies:\n  - name: a\n    markers_mm: [[0,0,0],[10,0,0],[0,q,0]]\n", "rb.yaml");
  ASSERT_FALSE(line.ok());
  EXPECT_NE(line.status().message().find("rb.yaml:3"), std::string::npos)
      << line.status().ToString();
}

TEST(RigidBodyFile, WriteAndReadAFile) {
  const auto path = std::filesystem::temp_directory_path() / "mocap_rigid_body_test.yaml";
  RigidBodySet set;
  set.bodies = {Drone()};
  ASSERT_TRUE(WriteRigidBodies(path, set).ok());
  auto read = ReadRigidBodies(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->bodies[0].name, "drone");
  std::filesystem::remove(path);
  EXPECT_FALSE(ReadRigidBodies(path).ok());
  set.bodies[0].markers_in_body_m.resize(2);
  EXPECT_FALSE(WriteRigidBodies(path, set).ok());  // invalid: nothing written
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(DefineRigidBody, OriginAtTheCentroidAxesOfTheWorld) {
  const std::vector<Eigen::Vector3d> seen = {{1, 2, 1}, {1.2, 2, 1}, {1, 2.1, 1}};
  auto body = DefineRigidBody("b", seen);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& m : body->markers_in_body_m) sum += m;
  EXPECT_LT(sum.norm(), 1e-12);
  EXPECT_NEAR((body->markers_in_body_m[1] - body->markers_in_body_m[0]).x(), 0.2, 1e-12);
  EXPECT_FALSE(DefineRigidBody("b", std::vector<Eigen::Vector3d>{{0, 0, 0}, {1, 0, 0}}).ok());
  EXPECT_FALSE(DefineRigidBody("", seen).ok());
}

RigidBodyDefinition Moved(RigidBodyDefinition body, std::string name, const RigidTransform& t) {
  body.name = std::move(name);
  for (auto& m : body.markers_in_body_m) m = t * m;
  return body;
}

TEST(RigidBodyGeometry, DistinctBodiesHaveNoProblem) {
  RigidBodySet set;
  set.bodies = {Drone(),
                Body("other", {{0, 0, 0}, {0.25, 0, 0}, {0.05, 0.17, 0}, {0.1, 0.05, 0.06}})};
  EXPECT_TRUE(CheckRigidBodyGeometry(set).empty());
}

TEST(RigidBodyGeometry, TwoBodiesAlikeAreFlaggedWithTheirSeparation) {
  RigidBodySet set;
  RigidBodyDefinition twin =
      Moved(Drone(), "twin",
            RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                           {1, 0, 0}));
  twin.markers_in_body_m[2] += Eigen::Vector3d(0.002, 0, 0);        // 2 mm: under 4 mm RMS
  std::swap(twin.markers_in_body_m[0], twin.markers_in_body_m[3]);  // order does not matter
  set.bodies = {Drone(), twin};
  const auto problems = CheckRigidBodyGeometry(set);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("'drone' and 'twin'"), std::string::npos)
      << problems[0].message;
  EXPECT_GT(problems[0].separation_m, 0.0);
  EXPECT_LT(problems[0].separation_m, 0.002);
  // Moved 3 cm apart, they are told apart.
  set.bodies[1].markers_in_body_m[1] += Eigen::Vector3d(0, 0.03, 0);
  EXPECT_TRUE(CheckRigidBodyGeometry(set).empty());
}

TEST(RigidBodyGeometry, AMirrorImageIsFlagged) {
  RigidBodySet set;
  RigidBodyDefinition mirror = Drone();
  mirror.name = "mirror";
  for (auto& m : mirror.markers_in_body_m) m.y() = -m.y();
  set.bodies = {Drone(), mirror};
  const auto problems = CheckRigidBodyGeometry(set);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("mirror image"), std::string::npos) << problems[0].message;
}

TEST(RigidBodyGeometry, ASymmetricBodyIsFlagged) {
  RigidBodySet set;
  set.bodies = {Body("square", {{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.1, 0}, {0, 0.1, 0}})};
  const auto problems = CheckRigidBodyGeometry(set);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("symmetric"), std::string::npos) << problems[0].message;
  EXPECT_LT(problems[0].separation_m, 1e-9);
}

}  // namespace
}  // namespace mocap::reconstruct

namespace mocap::reconstruct {
namespace {

TEST(RigidBodyGeometry, AThreeMarkerBodyWhoseTriangleAnotherHasIsFlagged) {
  RigidBodySet set;
  set.bodies = {{"four", {{0, 0, 0}, {0.15, 0, 0.02}, {0.02, 0.11, 0.01}, {-0.07, 0.2, 0.04}}},
                {"three", {{1, 1, 1}, {1.15, 1.0, 1.02}, {1.02, 1.11, 1.01}}}};  // four's 0, 1, 2
  const auto problems = CheckRigidBodyGeometry(set);
  bool found = false;
  for (const auto& p : problems)
    found = found || p.message.find("'three' has 3 markers") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST(RigidBodyFile, NamesAndCountsThatCouldNotBeReadBackAreRefused) {
  EXPECT_FALSE(
      DefineRigidBody("-", std::vector<Eigen::Vector3d>{{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}}).ok());
  EXPECT_FALSE(
      DefineRigidBody(".x", std::vector<Eigen::Vector3d>{{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}})
          .ok());
  RigidBodySet many;
  for (int b = 0; b < 65; ++b) {
    many.bodies.push_back({"b" + std::to_string(b), {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}}});
  }
  EXPECT_FALSE(ValidateRigidBodies(many).ok());
  // Markers 5.0004 mm apart write and read back (the file keeps 6 decimals).
  RigidBodySet close;
  close.bodies = {{"c", {{0, 0, 0}, {0.0050004, 0, 0}, {0, 0.1, 0}}}};
  auto again = ParseRigidBodies(FormatRigidBodies(close), "c.yaml");
  EXPECT_TRUE(again.ok()) << again.status().ToString();
}

}  // namespace
}  // namespace mocap::reconstruct

namespace mocap::reconstruct {
namespace {

// Found by the fuzzer: an empty set must write a file that reads back.
TEST(RigidBodyFile, AnEmptySetRoundTrips) {
  auto read = ParseRigidBodies(FormatRigidBodies({}), "empty.yaml");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_TRUE(read->bodies.empty());
}

}  // namespace
}  // namespace mocap::reconstruct
