#include "mocap/core/analysis/motion_library.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "mocap/core/analysis/evaluation.h"
#include "mocap/core/analysis/labels.h"
#include "mocap/core/analysis/motion_database.h"
#include "mocap/core/analysis/recognition.h"
#include "mocap/testing/validation.h"

namespace mocap::analysis {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr double kRateHz = 60.0;

// A wrist doing exercise "swing" (a 1 Hz swing along x) or "lift" (a 0.7 Hz
// rise and fall along y), with a little noise.
void AppendExercise(const std::string& name, int frames, std::mt19937* rng,
                    std::vector<Eigen::Vector3d>* points, std::vector<LabelInterval>* labels) {
  std::normal_distribution<double> noise(0.0, 0.0005);
  const int begin = static_cast<int>(points->size());
  for (int f = 0; f < frames; ++f) {
    const double t = f / kRateHz;
    Eigen::Vector3d p(0.2, 1.0, 0.1);
    if (name == "swing") {
      p.x() += 0.3 * std::sin(2 * M_PI * 1.0 * t);
    } else {
      p.y() += 0.25 * std::sin(2 * M_PI * 0.7 * t);
      p.z() += 0.05 * std::sin(2 * M_PI * 1.4 * t);
    }
    points->push_back(p + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng)));
  }
  labels->push_back({{begin, begin + frames}, name});
}

MotionTrajectories MakeMotion(const std::string& motion_name,
                              const std::vector<std::pair<std::string, int>>& exercises,
                              std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Eigen::Vector3d> points;
  MotionTrajectories m;
  m.name = motion_name;
  m.source = motion_name + ".htr";
  m.frame_rate_hz = kRateHz;
  for (const auto& [name, frames] : exercises)
    AppendExercise(name, frames, &rng, &points, &m.labels);
  m.num_frames = static_cast<int>(points.size());
  PointSequence wrist(m.num_frames, 3);
  for (int f = 0; f < m.num_frames; ++f) wrist.row(f) = points[f].transpose();
  m.parts[static_cast<int>(BodyPart::kLeftWrist)] = wrist;
  return m;
}

LibraryOptions WristOnly() {
  LibraryOptions options = DefaultLibraryOptions();
  options.parts = {BodyPart::kLeftWrist};
  return options;
}

MotionLibrary TrainingLibrary() {
  auto library = MotionLibrary::Build(
      {MakeMotion("train", {{"swing", 600}, {"lift", 600}, {"swing", 300}}, 1)}, WristOnly());
  if (!library.ok()) ADD_FAILURE() << library.status();
  return std::move(library).value();
}

TEST(MotionLibraryTest, BuildClustersSegmentsIntoPurePrimitives) {
  const MotionLibrary library = TrainingLibrary();
  ASSERT_EQ(library.parts().size(), 1u);
  const PartModel& part = library.parts()[0];
  EXPECT_GT(part.segments.size(), 20u);
  EXPECT_GE(part.num_symbols, 2);
  EXPECT_LT(part.num_symbols, static_cast<int>(part.segments.size()));
  ASSERT_EQ(part.medoid_of_symbol.size(), static_cast<std::size_t>(part.num_symbols));
  for (int s = 0; s < part.num_symbols; ++s) {
    EXPECT_EQ(part.segments[part.medoid_of_symbol[s]].symbol, s);
  }
  // Segments tile each motion in time order.
  for (std::size_t k = 1; k < part.segments.size(); ++k) {
    EXPECT_EQ(part.segments[k].frames.begin, part.segments[k - 1].frames.end - 1);
  }
  const auto table = ClusteringTable(library);
  ASSERT_EQ(table.size(), 1u);
  EXPECT_GT(table[0].purity, 0.9) << "swing and lift primitives should not mix";
  EXPECT_FALSE(part.transitions.empty());
}

TEST(MotionLibraryTest, IndexingGivesKnownSymbolsToSimilarMotion) {
  const MotionLibrary library = TrainingLibrary();
  const MotionTrajectories test = MakeMotion("test", {{"lift", 400}, {"swing", 400}}, 2);
  auto table = library.Index(test);
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_EQ(table->parts.size(), 1u);
  const SymbolSequence& s = table->parts[0];
  EXPECT_GT(s.symbols.size(), 5u);
  EXPECT_LT(s.CountUnknown(), static_cast<int>(s.symbols.size()) / 3);
  EXPECT_EQ(s.SymbolAt(-1), kUnknownSymbol);
  EXPECT_EQ(s.SymbolAt(s.segments[1].begin + 1), s.symbols[1]);
}

TEST(MotionLibraryTest, RepairFillsUnknownBetweenKnownNeighbours) {
  PartModel part;
  part.num_symbols = 4;
  part.transitions = {{{0, 1}, 5}, {{1, 2}, 5}, {{0, 3}, 1}, {{3, 2}, 1}};
  SymbolSequence s;
  s.symbols = {0, kUnknownSymbol, 2, kUnknownSymbol, kUnknownSymbol, 1};
  s.segments.resize(s.symbols.size());
  EXPECT_EQ(RepairWithTransitions(part, &s), 1);
  // 0 ? 2: both 1 (5 * 5) and 3 (1 * 1) fit; the larger count product wins.
  EXPECT_THAT(s.symbols, ::testing::ElementsAre(0, 1, 2, kUnknownSymbol, kUnknownSymbol, 1));
  // No arc P -> X -> N: unchanged.
  SymbolSequence t;
  t.symbols = {2, kUnknownSymbol, 0};
  EXPECT_EQ(RepairWithTransitions(part, &t), 0);
  EXPECT_EQ(t.symbols[1], kUnknownSymbol);
}

TEST(MotionLibraryTest, TransitionsCountOnlyKnownNeighbours) {
  TransitionCounts counts;
  CountTransitions({0, 1, 0, 1, kUnknownSymbol, 2}, &counts);
  EXPECT_EQ(counts.size(), 2u);
  EXPECT_EQ((counts[{0, 1}]), 2);
  EXPECT_EQ((counts[{1, 0}]), 1);
}

TEST(MotionLibraryTest, RecognitionLabelsHeldOutMotion) {
  const MotionLibrary library = TrainingLibrary();
  const MotionTrajectories test = MakeMotion("test", {{"lift", 500}, {"swing", 500}}, 3);
  for (RecognitionMethod method :
       {RecognitionMethod::kLiteral, RecognitionMethod::kWindowedLikelihood}) {
    auto table = library.Index(test);
    ASSERT_TRUE(table.ok());
    RecognitionOptions options;
    options.method = method;
    auto result = Recognize(library, std::move(*table), test.num_frames, kRateHz, options);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_FALSE(result->intervals.empty());
    EXPECT_EQ(result->intervals.front().frames.begin, 0);
    EXPECT_EQ(result->intervals.back().frames.end, test.num_frames);
    for (std::size_t i = 1; i < result->intervals.size(); ++i) {
      EXPECT_EQ(result->intervals[i].frames.begin, result->intervals[i - 1].frames.end);
    }
    const double accuracy = FrameAccuracy(*result, test.labels, test.num_frames);
    EXPECT_GT(accuracy, method == RecognitionMethod::kLiteral ? 0.5 : 0.85)
        << RecognitionMethodName(method);
  }
}

TEST(MotionLibraryTest, SearchFindsTheMatchingExercise) {
  const MotionLibrary library = TrainingLibrary();
  const MotionTrajectories query = MakeMotion("query", {{"lift", 240}}, 4);
  auto table = library.Index(query);
  ASSERT_TRUE(table.ok());
  auto hits = Search(library, *table, query.num_frames, 3);
  ASSERT_TRUE(hits.ok()) << hits.status();
  ASSERT_FALSE(hits->empty());
  const MotionTrajectories& m = library.motions()[(*hits)[0].motion];
  EXPECT_EQ(SegmentLabel(m, (*hits)[0].frames), "lift");
  for (std::size_t i = 1; i < hits->size(); ++i) EXPECT_LE((*hits)[i].score, (*hits)[i - 1].score);
}

TEST(MotionLibraryTest, CropFramesKeepsTheRangeOfEveryPart) {
  MotionTrajectories m = MakeMotion("m", {{"swing", 100}}, 5);
  const PointSequence wrist = m.parts[static_cast<int>(BodyPart::kLeftWrist)];
  ASSERT_TRUE(CropFrames(10, 19, &m).ok());
  EXPECT_EQ(m.num_frames, 10);
  const PointSequence& cut = m.parts[static_cast<int>(BodyPart::kLeftWrist)];
  ASSERT_EQ(cut.rows(), 10);
  EXPECT_EQ(cut.row(0), wrist.row(10));
  EXPECT_EQ(cut.row(9), wrist.row(19));
  EXPECT_EQ(m.parts[static_cast<int>(BodyPart::kRightWrist)].rows(), 0);  // absent stays absent
  ASSERT_TRUE(CropFrames(5, -1, &m).ok());                                // -1: to the last frame
  EXPECT_EQ(m.num_frames, 5);
  EXPECT_EQ(m.parts[static_cast<int>(BodyPart::kLeftWrist)].row(0), wrist.row(15));
  const Status outside = CropFrames(2, 5, &m);
  EXPECT_EQ(outside.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(outside.message(), "m.htr: frame range 2..5 is not inside 0..4");
  EXPECT_FALSE(CropFrames(4, 3, &m).ok());
  EXPECT_EQ(m.num_frames, 5);  // unchanged by a failure
}

TEST(MotionLibraryTest, BuildRejectsBadInput) {
  EXPECT_EQ(MotionLibrary::Build({}, WristOnly()).status().code(), ErrorCode::kInvalidArgument);
  LibraryOptions bad = WristOnly();
  bad.threshold = -1.0;
  EXPECT_EQ(MotionLibrary::Build({MakeMotion("m", {{"swing", 100}}, 1)}, bad).status().code(),
            ErrorCode::kInvalidArgument);
  MotionTrajectories no_wrist = MakeMotion("m", {{"swing", 100}}, 1);
  no_wrist.parts[static_cast<int>(BodyPart::kLeftWrist)] = PointSequence();
  auto result = MotionLibrary::Build({no_wrist}, WristOnly());
  EXPECT_THAT(result.status().message(), HasSubstr("left_wrist"));
}

class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mocap_db_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(DatabaseTest, SaveAndLoadReproduceTheLibrary) {
  const MotionLibrary library = TrainingLibrary();
  const fs::path db = dir_ / "motions.db";
  ASSERT_TRUE(SaveMotionLibrary(db, library).ok());
  auto loaded = LoadMotionLibrary(db);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->motions().size(), 1u);
  EXPECT_EQ(loaded->motions()[0].labels.size(), 3u);
  EXPECT_TRUE(loaded->motions()[0].parts[static_cast<int>(BodyPart::kLeftWrist)].isApprox(
      library.motions()[0].parts[static_cast<int>(BodyPart::kLeftWrist)]));
  const PartModel& a = library.parts()[0];
  const PartModel& b = loaded->parts()[0];
  EXPECT_EQ(a.num_symbols, b.num_symbols);
  EXPECT_EQ(a.threshold, b.threshold);
  EXPECT_EQ(a.transitions, b.transitions);
  EXPECT_EQ(a.medoid_of_symbol, b.medoid_of_symbol);
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t k = 0; k < a.segments.size(); ++k) {
    EXPECT_EQ(a.segments[k].frames, b.segments[k].frames);
    EXPECT_EQ(a.segments[k].symbol, b.segments[k].symbol);
  }
  EXPECT_EQ(loaded->options().dtw.normalize_by_length, library.options().dtw.normalize_by_length);
  // Indexing with the loaded library gives the same symbols.
  const MotionTrajectories test = MakeMotion("test", {{"swing", 300}}, 5);
  EXPECT_EQ(library.Index(test)->parts[0].symbols, loaded->Index(test)->parts[0].symbols);
  auto motions = LoadDatabaseMotions(db);
  ASSERT_TRUE(motions.ok());
  EXPECT_EQ(motions->size(), 1u);
}

TEST_F(DatabaseTest, RejectsOtherFilesAndVersions) {
  const fs::path text = dir_ / "notes.db";
  std::ofstream(text) << "not a database at all, just text that is long enough to be a header";
  EXPECT_FALSE(LoadMotionLibrary(text).ok());
  EXPECT_FALSE(LoadDatabaseMotions(text).ok());
  EXPECT_EQ(LoadMotionLibrary(dir_ / "absent.db").status().code(), ErrorCode::kNotFound);

  const fs::path db = dir_ / "motions.db";
  ASSERT_TRUE(SaveMotionLibrary(db, TrainingLibrary()).ok());
  // Pretend a future build wrote it.
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.string().c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "UPDATE meta SET value='99' WHERE key='schema_version'", nullptr,
                         nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(raw);
  auto loaded = LoadMotionLibrary(db);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("schema version 99"));
  // A save refuses too, leaving the file as it was.
  EXPECT_FALSE(SaveMotionLibrary(db, TrainingLibrary()).ok());
}

// Another program's SQLite file, with a table of our name but other columns
// (it gave SQLite's "no such column: value"), or a non-numeric version.
TEST_F(DatabaseTest, ForeignSqliteFilesAreNamedAsSuch) {
  for (const char* sql : {"CREATE TABLE meta (id INTEGER, note TEXT)",
                          "CREATE TABLE meta (key TEXT, value TEXT); "
                          "INSERT INTO meta VALUES ('schema_version', 'beta')",
                          "CREATE TABLE meta (key TEXT, value TEXT); "
                          "INSERT INTO meta VALUES ('schema_version', NULL)"}) {
    SCOPED_TRACE(sql);
    const fs::path db = dir_ / "foreign.db";
    fs::remove(db);
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.string().c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(raw);
    auto loaded = LoadMotionLibrary(db);
    ASSERT_FALSE(loaded.ok());
    EXPECT_THAT(loaded.status().message(), HasSubstr("not a motion database"));
    EXPECT_FALSE(LoadDatabaseMotions(db).ok());
    EXPECT_FALSE(SaveMotionLibrary(db, TrainingLibrary()).ok());
  }
}

TEST_F(DatabaseTest, RejectsInconsistentContentWithoutCrashing) {
  const fs::path db = dir_ / "motions.db";
  const char* corruptions[] = {
      "UPDATE parts SET num_symbols=-1",
      "UPDATE parts SET num_symbols=2000000000",
      "UPDATE parts SET threshold=0",
      "INSERT INTO transitions VALUES ('left_wrist', 0, 999, 1)",
      "UPDATE transitions SET count=0",
      "UPDATE motions SET num_frames=178956971",
      "UPDATE motions SET frame_rate_hz=-5",
      "UPDATE meta SET value='2' WHERE key='dtw.axis_weights'",
      "UPDATE meta SET value='-3' WHERE key='dtw.sakoe_chiba_radius'",
      "DELETE FROM primitives",
  };
  for (const char* sql : corruptions) {
    ASSERT_TRUE(SaveMotionLibrary(db, TrainingLibrary()).ok());
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.string().c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    sqlite3_close(raw);
    auto loaded = LoadMotionLibrary(db);
    EXPECT_FALSE(loaded.ok()) << sql;
    EXPECT_THAT(loaded.status().message(), HasSubstr("motions.db")) << sql;
  }
}

TEST(LabelsTest, ReadsCmuFormatAndCsv) {
  const fs::path dir = fs::temp_directory_path() / ("mocap_labels_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "names.txt") << "JumpJack\nJog\nSquat\n";
  std::ofstream(dir / "ok.txt") << "1 1 3\n3 2\n";
  auto labels = ReadFrameLabels(dir / "ok.txt", dir / "names.txt", 12, 58);
  ASSERT_TRUE(labels.ok()) << labels.status();
  ASSERT_EQ(labels->size(), 3u);
  EXPECT_EQ((*labels)[0].name, "JumpJack");
  EXPECT_EQ((*labels)[0].frames, (FrameRange{0, 24}));
  EXPECT_EQ((*labels)[1].frames, (FrameRange{24, 48}));
  EXPECT_EQ((*labels)[2].frames, (FrameRange{48, 58}));
  EXPECT_THAT(ReadFrameLabels(dir / "ok.txt", dir / "names.txt", 12, 100).status().message(),
              HasSubstr("do not cover"));
  EXPECT_THAT(ReadFrameLabels(dir / "ok.txt", dir / "names.txt", 12, 30).status().message(),
              HasSubstr("more labels than"));
  std::ofstream(dir / "bad.txt") << "1 x\n";
  EXPECT_THAT(ReadFrameLabels(dir / "bad.txt", dir / "names.txt", 12, 24).status().message(),
              HasSubstr("bad.txt:1:"));
  std::ofstream(dir / "nine.txt") << "9\n";
  EXPECT_THAT(ReadFrameLabels(dir / "nine.txt", dir / "names.txt", 12, 12).status().message(),
              HasSubstr("label 9 has no name"));

  std::ofstream(dir / "l.csv") << "start_frame,end_frame,name\n0,9,Squat\n20,29,Jog\n";
  auto csv = ReadLabelCsv(dir / "l.csv", 30);
  ASSERT_TRUE(csv.ok()) << csv.status();
  EXPECT_EQ((*csv)[1].frames, (FrameRange{20, 30}));
  EXPECT_EQ(LabelPerFrame(*csv, 30)[15], "");
  std::ofstream(dir / "over.csv") << "0,9,Squat\n5,12,Jog\n";
  EXPECT_THAT(ReadLabelCsv(dir / "over.csv", 30).status().message(), HasSubstr("over.csv:2:"));
  std::ofstream(dir / "bom.csv") << "\xEF\xBB\xBFstart_frame,end_frame,name\r\n0,9,Squat\r\n";
  auto bom = ReadLabelCsv(dir / "bom.csv", 30);
  ASSERT_TRUE(bom.ok()) << bom.status();
  EXPECT_EQ((*bom)[0].name, "Squat");
  std::ofstream(dir / "out.csv") << "0,40,Squat\n";
  EXPECT_THAT(ReadLabelCsv(dir / "out.csv", 30).status().message(), HasSubstr("not inside"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocap::analysis

namespace mocap::analysis {
namespace {

TEST(EvaluationTest, ScoresSeparateKnownAndOpenSetFrames) {
  Recognition r;
  r.intervals = {{{0, 10}, "swing"}, {{10, 20}, "unknown"}, {{20, 30}, "lift"}};
  const std::vector<LabelInterval> truth = {
      {{0, 10}, "swing"}, {{10, 20}, "jog"}, {{20, 25}, "lift"}, {{25, 30}, "swing"}};
  const RecognitionScores s = ScoreRecognition(r, truth, {"lift", "swing"}, 30);
  EXPECT_EQ(s.labelled_frames, 30);
  EXPECT_EQ(s.known_frames, 20);
  EXPECT_DOUBLE_EQ(s.all_frames, 15.0 / 30);  // jog is never right
  EXPECT_DOUBLE_EQ(s.known_exercises, 15.0 / 20);
  EXPECT_DOUBLE_EQ(s.open_set, 25.0 / 30);  // jog frames right as unknown
  EXPECT_DOUBLE_EQ(FrameAccuracy(r, truth, 30), s.all_frames);
}

// The messages say the option in words ("DTW threshold", "merge factor").
TEST(MotionLibraryTest, ValidateLibraryOptionsNamesTheInvalidField) {
  using Spoil = testing::SpoiledField<LibraryOptions>;
  testing::ExpectErrorsNameFields(
      LibraryOptions{}, ValidateLibraryOptions,
      {
          Spoil{"DTW threshold", [](LibraryOptions& o) { o.threshold = -1.0; }},
          Spoil{"threshold quantile", [](LibraryOptions& o) { o.threshold_quantile = 1.5; }},
          Spoil{"merge factor", [](LibraryOptions& o) { o.merge_factor = -0.5; }},
      });
}

}  // namespace
}  // namespace mocap::analysis
