#include "mocap/core/analysis/motion_database.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "mocap/core/text.h"

namespace mocap::analysis {
namespace {

constexpr char kSchema[] = R"sql(
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS motions (
  id INTEGER PRIMARY KEY, name TEXT NOT NULL, source TEXT NOT NULL,
  frame_rate_hz REAL NOT NULL, num_frames INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS trajectories (
  motion_id INTEGER NOT NULL REFERENCES motions(id), part TEXT NOT NULL,
  positions_m BLOB NOT NULL,  -- num_frames x 3 float64, row-major, body frame
  PRIMARY KEY (motion_id, part));
CREATE TABLE IF NOT EXISTS labels (
  motion_id INTEGER NOT NULL REFERENCES motions(id), begin_frame INTEGER NOT NULL,
  end_frame INTEGER NOT NULL,  -- exclusive
  name TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS parts (
  part TEXT PRIMARY KEY, position INTEGER NOT NULL, threshold REAL NOT NULL,
  num_symbols INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS segments (
  part TEXT NOT NULL, ordinal INTEGER NOT NULL, motion_id INTEGER NOT NULL,
  begin_frame INTEGER NOT NULL, end_frame INTEGER NOT NULL, symbol INTEGER NOT NULL,
  PRIMARY KEY (part, ordinal));
CREATE TABLE IF NOT EXISTS primitives (
  part TEXT NOT NULL, symbol INTEGER NOT NULL, medoid_ordinal INTEGER NOT NULL,
  PRIMARY KEY (part, symbol));
CREATE TABLE IF NOT EXISTS transitions (
  part TEXT NOT NULL, from_symbol INTEGER NOT NULL, to_symbol INTEGER NOT NULL,
  count INTEGER NOT NULL, PRIMARY KEY (part, from_symbol, to_symbol));
CREATE TABLE IF NOT EXISTS reference_symbols (
  name TEXT NOT NULL, part TEXT NOT NULL, symbol INTEGER NOT NULL, frames INTEGER NOT NULL,
  PRIMARY KEY (name, part, symbol));
)sql";

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

class Database {
 public:
  static Result<Database> Open(const std::filesystem::path& path, bool create) {
    sqlite3* raw = nullptr;
    const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0);
    const int rc = sqlite3_open_v2(path.string().c_str(), &raw, flags, nullptr);
    Database db(Db(raw), path.string());
    if (rc != SQLITE_OK) {
      return IoError(path.string() +
                     ": cannot open database: " + (raw ? sqlite3_errmsg(raw) : "out of memory"));
    }
    sqlite3_busy_timeout(raw, 5000);
    return db;
  }

  Status Exec(const char* sql) {
    char* error = nullptr;
    if (sqlite3_exec(db_.get(), sql, nullptr, nullptr, &error) != SQLITE_OK) {
      std::string message = error ? error : "unknown error";
      sqlite3_free(error);
      return IoError(path_ + ": " + message);
    }
    return Status::Ok();
  }

  Result<Stmt> Prepare(const char* sql) {
    sqlite3_stmt* raw = nullptr;
    if (sqlite3_prepare_v2(db_.get(), sql, -1, &raw, nullptr) != SQLITE_OK) {
      return IoError(path_ + ": " + sqlite3_errmsg(db_.get()));
    }
    return Stmt(raw);
  }

  Status Step(sqlite3_stmt* s) {
    const int rc = sqlite3_step(s);
    sqlite3_reset(s);
    if (rc != SQLITE_DONE) return IoError(path_ + ": " + sqlite3_errmsg(db_.get()));
    return Status::Ok();
  }

  // The schema version recorded in the file; 0 if it has no meta table.
  Result<int> SchemaVersion() {
    MOCAP_ASSIGN_OR_RETURN(Stmt s, Prepare("SELECT name FROM sqlite_master WHERE type='table' "
                                           "AND name='meta'"));
    const int rc = sqlite3_step(s.get());
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      return IoError(path_ + ": " + sqlite3_errmsg(db_.get()));
    }
    if (rc == SQLITE_DONE) {
      // Either no tables at all (a new file) or another kind of database.
      MOCAP_ASSIGN_OR_RETURN(Stmt any, Prepare("SELECT count(*) FROM sqlite_master"));
      if (sqlite3_step(any.get()) != SQLITE_ROW) {
        return IoError(path_ + ": " + sqlite3_errmsg(db_.get()));
      }
      if (sqlite3_column_int(any.get(), 0) != 0) {
        return InvalidArgumentError(path_ + ": is an SQLite file but not a motion database");
      }
      return 0;
    }
    // Another program's table called 'meta' has other columns: say what the
    // file is rather than passing on SQLite's "no such column".
    auto v = Prepare("SELECT value FROM meta WHERE key='schema_version'");
    if (!v.ok())
      return InvalidArgumentError(path_ + ": is an SQLite file but not a motion database");
    if (sqlite3_step(v->get()) != SQLITE_ROW) {
      return InvalidArgumentError(path_ + ": motion database without a schema version");
    }
    const unsigned char* text = sqlite3_column_text(v->get(), 0);
    const std::string value = text != nullptr ? reinterpret_cast<const char*>(text) : "";
    if (value.empty() || value.size() > 6 ||
        value.find_first_not_of("0123456789") != std::string::npos || std::stoi(value) == 0) {
      return InvalidArgumentError(
          path_ + ": is an SQLite file but not a motion database (schema version '" +
          value.substr(0, 20) + "')");
    }
    return std::stoi(value);
  }

  Status CheckVersion(bool allow_new) {
    auto version = SchemaVersion();
    if (!version.ok()) {
      // "file is not a database" surfaces here.
      return version.status();
    }
    if (*version == 0 && allow_new) return Status::Ok();
    if (*version != kMotionDatabaseSchemaVersion) {
      return InvalidArgumentError(path_ + ": motion database schema version " +
                                  std::to_string(*version) + ", this build reads version " +
                                  std::to_string(kMotionDatabaseSchemaVersion));
    }
    return Status::Ok();
  }

  const std::string& path() const { return path_; }

 private:
  Database(Db db, std::string path) : db_(std::move(db)), path_(std::move(path)) {}
  Db db_;
  std::string path_;
};

std::string Text(sqlite3_stmt* s, int column) {
  const unsigned char* t = sqlite3_column_text(s, column);
  return t ? reinterpret_cast<const char*>(t) : "";
}

void BindText(sqlite3_stmt* s, int index, const std::string& text) {
  sqlite3_bind_text(s, index, text.c_str(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
}

std::optional<BodyPart> PartFromName(const std::string& name) { return ParseBodyPart(name); }

// Options as meta key/values.
std::map<std::string, std::string> OptionsToMeta(const LibraryOptions& o) {
  std::map<std::string, std::string> m;
  auto num = [](double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  };
  m["trajectory_frame"] = std::string(TrajectoryFrameName(o.trajectory_frame));
  m["segmentation.zero_velocity_tolerance_m_per_s"] =
      num(o.segmentation.zero_velocity_tolerance_m_per_s);
  m["segmentation.smoothing_window_frames"] =
      std::to_string(o.segmentation.smoothing_window_frames);
  m["segmentation.variance_threshold_m2"] = num(o.segmentation.variance_threshold_m2);
  m["segmentation.spatial_check"] = o.segmentation.spatial_check ? "1" : "0";
  m["segmentation.spatial_match"] =
      o.segmentation.spatial_match == SegmentationOptions::SpatialMatch::kExact ? "exact"
                                                                                : "nearest";
  m["dtw.sakoe_chiba_radius"] =
      o.dtw.sakoe_chiba_radius ? std::to_string(*o.dtw.sakoe_chiba_radius) : "";
  m["dtw.normalize_by_length"] = o.dtw.normalize_by_length ? "1" : "0";
  std::string weights;
  for (double w : o.dtw.axis_weights) weights += (weights.empty() ? "" : ",") + num(w);
  m["dtw.axis_weights"] = weights;
  m["clustering"] = std::string(ClusteringMethodName(o.clustering));
  m["threshold"] = o.threshold ? num(*o.threshold) : "";
  m["threshold_quantile"] = num(o.threshold_quantile);
  m["merge_factor"] = num(o.merge_factor);
  return m;
}

Result<LibraryOptions> OptionsFromMeta(const std::map<std::string, std::string>& m,
                                       const std::string& path) {
  LibraryOptions o;
  auto get = [&](const char* key) -> Result<std::string> {
    auto it = m.find(key);
    if (it == m.end()) return InvalidArgumentError(path + ": meta lacks '" + key + "'");
    return it->second;
  };
  auto number = [&](const char* key, double* out) -> Status {
    MOCAP_ASSIGN_OR_RETURN(std::string v, get(key));
    if (!text::ParseDouble(v, out)) {
      return InvalidArgumentError(path + ": meta '" + key + "' is not a number");
    }
    return Status::Ok();
  };
  MOCAP_ASSIGN_OR_RETURN(std::string frame, get("trajectory_frame"));
  auto parsed_frame = ParseTrajectoryFrame(frame);
  if (!parsed_frame) return InvalidArgumentError(path + ": bad trajectory_frame");
  o.trajectory_frame = *parsed_frame;
  MOCAP_RETURN_IF_ERROR(number("segmentation.zero_velocity_tolerance_m_per_s",
                               &o.segmentation.zero_velocity_tolerance_m_per_s));
  double window = 0;
  MOCAP_RETURN_IF_ERROR(number("segmentation.smoothing_window_frames", &window));
  if (!(window >= 1 && window <= 1e6)) return InvalidArgumentError(path + ": bad smoothing window");
  o.segmentation.smoothing_window_frames = static_cast<int>(window);
  MOCAP_RETURN_IF_ERROR(
      number("segmentation.variance_threshold_m2", &o.segmentation.variance_threshold_m2));
  MOCAP_ASSIGN_OR_RETURN(std::string spatial, get("segmentation.spatial_check"));
  o.segmentation.spatial_check = spatial == "1";
  MOCAP_ASSIGN_OR_RETURN(std::string match, get("segmentation.spatial_match"));
  if (match != "exact" && match != "nearest") {
    return InvalidArgumentError(path + ": bad segmentation.spatial_match");
  }
  o.segmentation.spatial_match = match == "exact"
                                     ? SegmentationOptions::SpatialMatch::kExact
                                     : SegmentationOptions::SpatialMatch::kNearestBreakpoint;
  MOCAP_ASSIGN_OR_RETURN(std::string radius, get("dtw.sakoe_chiba_radius"));
  if (!radius.empty()) {
    long long r = 0;
    if (!text::ParseInt(radius, &r) || r < 0 || r > 1000000000) {
      return InvalidArgumentError(path + ": bad dtw.sakoe_chiba_radius");
    }
    o.dtw.sakoe_chiba_radius = static_cast<int>(r);
  }
  MOCAP_ASSIGN_OR_RETURN(std::string normalize, get("dtw.normalize_by_length"));
  o.dtw.normalize_by_length = normalize == "1";
  MOCAP_ASSIGN_OR_RETURN(std::string weights, get("dtw.axis_weights"));
  std::stringstream ws(weights);
  for (std::string w; std::getline(ws, w, ',');) {
    double v = 0;
    if (!text::ParseDouble(w, &v)) return InvalidArgumentError(path + ": bad dtw.axis_weights");
    o.dtw.axis_weights.push_back(v);
  }
  MOCAP_ASSIGN_OR_RETURN(std::string method, get("clustering"));
  o.clustering = method == ClusteringMethodName(ClusteringMethod::kLeader)
                     ? ClusteringMethod::kLeader
                     : ClusteringMethod::kPaper;
  MOCAP_ASSIGN_OR_RETURN(std::string threshold, get("threshold"));
  if (!threshold.empty()) {
    double t = 0;
    if (!text::ParseDouble(threshold, &t)) return InvalidArgumentError(path + ": bad threshold");
    o.threshold = t;
  }
  MOCAP_RETURN_IF_ERROR(number("threshold_quantile", &o.threshold_quantile));
  MOCAP_RETURN_IF_ERROR(number("merge_factor", &o.merge_factor));
  const Status valid = ValidateLibraryOptions(o);
  if (!valid.ok()) return valid.WithContext(path + ": stored options");
  return o;
}

Result<std::vector<MotionTrajectories>> ReadMotions(Database& db) {
  std::vector<MotionTrajectories> motions;
  std::map<long long, std::size_t> index_of;
  MOCAP_ASSIGN_OR_RETURN(Stmt m, db.Prepare("SELECT id, name, source, frame_rate_hz, num_frames "
                                            "FROM motions ORDER BY id"));
  while (sqlite3_step(m.get()) == SQLITE_ROW) {
    MotionTrajectories t;
    index_of[sqlite3_column_int64(m.get(), 0)] = motions.size();
    t.name = Text(m.get(), 1);
    t.source = Text(m.get(), 2);
    t.frame_rate_hz = sqlite3_column_double(m.get(), 3);
    const long long frames = sqlite3_column_int64(m.get(), 4);
    if (!(t.frame_rate_hz > 0.0 && std::isfinite(t.frame_rate_hz)) || frames < 2 ||
        frames > std::numeric_limits<int>::max() / 3) {
      return InvalidArgumentError(db.path() + ": motion '" + t.name +
                                  "' has a bad frame rate or frame count");
    }
    t.num_frames = static_cast<int>(frames);
    motions.push_back(std::move(t));
  }
  MOCAP_ASSIGN_OR_RETURN(Stmt tr,
                         db.Prepare("SELECT motion_id, part, positions_m FROM trajectories"));
  while (sqlite3_step(tr.get()) == SQLITE_ROW) {
    auto it = index_of.find(sqlite3_column_int64(tr.get(), 0));
    const auto part = PartFromName(Text(tr.get(), 1));
    if (it == index_of.end() || !part) {
      return InvalidArgumentError(db.path() + ": trajectory of an unknown motion or part");
    }
    MotionTrajectories& t = motions[it->second];
    const long long bytes = sqlite3_column_bytes(tr.get(), 2);
    if (bytes !=
        static_cast<long long>(t.num_frames) * 3 * static_cast<long long>(sizeof(double))) {
      return InvalidArgumentError(db.path() + ": trajectory of motion '" + t.name +
                                  "' has the wrong size");
    }
    PointSequence points(t.num_frames, 3);
    if (bytes > 0)
      std::memcpy(points.data(), sqlite3_column_blob(tr.get(), 2), static_cast<std::size_t>(bytes));
    if (!points.allFinite()) {
      return InvalidArgumentError(db.path() + ": trajectory of motion '" + t.name +
                                  "' has non-finite values");
    }
    t.parts[static_cast<int>(*part)] = std::move(points);
  }
  MOCAP_ASSIGN_OR_RETURN(Stmt l, db.Prepare("SELECT motion_id, begin_frame, end_frame, name "
                                            "FROM labels ORDER BY motion_id, begin_frame"));
  while (sqlite3_step(l.get()) == SQLITE_ROW) {
    auto it = index_of.find(sqlite3_column_int64(l.get(), 0));
    if (it == index_of.end()) return InvalidArgumentError(db.path() + ": label of unknown motion");
    motions[it->second].labels.push_back(
        {{sqlite3_column_int(l.get(), 1), sqlite3_column_int(l.get(), 2)}, Text(l.get(), 3)});
  }
  return motions;
}

}  // namespace

Result<std::vector<MotionTrajectories>> LoadDatabaseMotions(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::vector<MotionTrajectories>{};
  MOCAP_ASSIGN_OR_RETURN(Database db, Database::Open(path, /*create=*/false));
  MOCAP_ASSIGN_OR_RETURN(int version, db.SchemaVersion());
  if (version == 0) return std::vector<MotionTrajectories>{};
  MOCAP_RETURN_IF_ERROR(db.CheckVersion(false));
  return ReadMotions(db);
}

namespace {

// Motion id in the database -> index in ReadMotions' order.
Result<std::map<long long, int>> ReadMotionIndex(Database& db) {
  std::map<long long, int> index_of;
  MOCAP_ASSIGN_OR_RETURN(Stmt m, db.Prepare("SELECT id FROM motions ORDER BY id"));
  for (int i = 0; sqlite3_step(m.get()) == SQLITE_ROW; ++i)
    index_of[sqlite3_column_int64(m.get(), 0)] = i;
  return index_of;
}

Result<std::map<std::string, std::string>> ReadMeta(Database& db) {
  std::map<std::string, std::string> meta;
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("SELECT key, value FROM meta"));
  while (sqlite3_step(s.get()) == SQLITE_ROW) meta[Text(s.get(), 0)] = Text(s.get(), 1);
  return meta;
}

// The parts table, in position order; each part is also appended to
// `options.parts`. Segments, primitives and transitions are filled later.
Result<std::vector<PartModel>> ReadPartModels(Database& db, const std::string& path,
                                              LibraryOptions& options) {
  std::vector<PartModel> parts;
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("SELECT part, threshold, num_symbols FROM parts "
                                            "ORDER BY position"));
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    const auto part = PartFromName(Text(s.get(), 0));
    if (!part) return InvalidArgumentError(path + ": unknown part " + Text(s.get(), 0));
    PartModel model;
    model.part = *part;
    model.threshold = sqlite3_column_double(s.get(), 1);
    const long long symbols = sqlite3_column_int64(s.get(), 2);
    if (!(model.threshold > 0.0 && std::isfinite(model.threshold)) || symbols < 0 ||
        symbols > 100000000) {
      return InvalidArgumentError(path + ": part " + Text(s.get(), 0) +
                                  " has a bad threshold or symbol count");
    }
    model.num_symbols = static_cast<int>(symbols);
    model.medoid_of_symbol.assign(model.num_symbols, -1);
    options.parts.push_back(*part);
    parts.push_back(std::move(model));
  }
  return parts;
}

// The model of the part named `name`, or nullptr.
PartModel* FindPartModel(std::vector<PartModel>& parts, const std::string& name) {
  const auto part = PartFromName(name);
  for (PartModel& p : parts) {
    if (part && p.part == *part) return &p;
  }
  return nullptr;
}

Status ReadSegments(Database& db, const std::string& path, const std::map<long long, int>& index_of,
                    const std::vector<MotionTrajectories>& motions, std::vector<PartModel>& parts) {
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("SELECT part, motion_id, begin_frame, end_frame, "
                                            "symbol FROM segments ORDER BY part, ordinal"));
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    PartModel* model = FindPartModel(parts, Text(s.get(), 0));
    auto motion = index_of.find(sqlite3_column_int64(s.get(), 1));
    const int begin = sqlite3_column_int(s.get(), 2);
    const int end = sqlite3_column_int(s.get(), 3);
    const int symbol = sqlite3_column_int(s.get(), 4);
    if (model == nullptr || motion == index_of.end() || begin < 0 || end <= begin ||
        end > motions[motion->second].num_frames || symbol < 0 || symbol >= model->num_symbols) {
      return InvalidArgumentError(path + ": inconsistent segments table");
    }
    model->segments.push_back({motion->second, {begin, end}, symbol});
  }
  return Status::Ok();
}

// Reads the primitives table and checks that every symbol has its medoid.
Status ReadPrimitives(Database& db, const std::string& path, std::vector<PartModel>& parts) {
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("SELECT part, symbol, medoid_ordinal FROM primitives"));
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    PartModel* model = FindPartModel(parts, Text(s.get(), 0));
    const int symbol = sqlite3_column_int(s.get(), 1);
    const int medoid = sqlite3_column_int(s.get(), 2);
    if (model == nullptr || symbol < 0 || symbol >= model->num_symbols || medoid < 0 ||
        medoid >= static_cast<int>(model->segments.size())) {
      return InvalidArgumentError(path + ": inconsistent primitives table");
    }
    model->medoid_of_symbol[symbol] = medoid;
  }
  for (const PartModel& p : parts) {
    if (p.num_symbols > static_cast<int>(p.segments.size()) ||
        std::count(p.medoid_of_symbol.begin(), p.medoid_of_symbol.end(), -1) != 0) {
      return InvalidArgumentError(path + ": part " + std::string(BodyPartName(p.part)) +
                                  " has symbols without a primitive");
    }
  }
  return Status::Ok();
}

Status ReadTransitions(Database& db, const std::string& path, std::vector<PartModel>& parts) {
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("SELECT part, from_symbol, to_symbol, count "
                                            "FROM transitions"));
  while (sqlite3_step(s.get()) == SQLITE_ROW) {
    PartModel* model = FindPartModel(parts, Text(s.get(), 0));
    const long long from = sqlite3_column_int64(s.get(), 1);
    const long long to = sqlite3_column_int64(s.get(), 2);
    const long long count = sqlite3_column_int64(s.get(), 3);
    if (model == nullptr || from < 0 || from >= model->num_symbols || to < 0 ||
        to >= model->num_symbols || count < 1 || count > std::numeric_limits<int>::max()) {
      return InvalidArgumentError(path + ": inconsistent transitions table");
    }
    model->transitions[{static_cast<int>(from), static_cast<int>(to)}] = static_cast<int>(count);
  }
  return Status::Ok();
}

// Every motion must carry the trajectory of every modelled part.
Status CheckMotionsHaveParts(const std::string& path, const std::vector<PartModel>& parts,
                             const std::vector<MotionTrajectories>& motions) {
  for (const PartModel& p : parts) {
    for (std::size_t m = 0; m < motions.size(); ++m) {
      if (motions[m].parts[static_cast<int>(p.part)].rows() != motions[m].num_frames) {
        return InvalidArgumentError(path + ": motion '" + motions[m].name + "' lacks the " +
                                    std::string(BodyPartName(p.part)) + " trajectory");
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Result<MotionLibrary> LoadMotionLibrary(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return NotFoundError(path.string() + ": no such database (create it with mocap db build)");
  }
  MOCAP_ASSIGN_OR_RETURN(Database db, Database::Open(path, /*create=*/false));
  MOCAP_RETURN_IF_ERROR(db.CheckVersion(false));
  MOCAP_ASSIGN_OR_RETURN(std::vector<MotionTrajectories> motions, ReadMotions(db));
  if (motions.empty())
    return FailedPreconditionError(path.string() + ": database holds no motions");
  MOCAP_ASSIGN_OR_RETURN(const auto index_of, ReadMotionIndex(db));
  MOCAP_ASSIGN_OR_RETURN(const auto meta, ReadMeta(db));
  MOCAP_ASSIGN_OR_RETURN(LibraryOptions options, OptionsFromMeta(meta, path.string()));
  options.parts.clear();
  MOCAP_ASSIGN_OR_RETURN(std::vector<PartModel> parts, ReadPartModels(db, path.string(), options));
  if (parts.empty()) return FailedPreconditionError(path.string() + ": no primitives built yet");
  MOCAP_RETURN_IF_ERROR(ReadSegments(db, path.string(), index_of, motions, parts));
  MOCAP_RETURN_IF_ERROR(ReadPrimitives(db, path.string(), parts));
  MOCAP_RETURN_IF_ERROR(ReadTransitions(db, path.string(), parts));
  MOCAP_RETURN_IF_ERROR(CheckMotionsHaveParts(path.string(), parts, motions));
  return MotionLibrary::FromParts(std::move(motions), std::move(options), std::move(parts));
}

namespace {

Status WriteMeta(Database& db, const MotionLibrary& library) {
  MOCAP_ASSIGN_OR_RETURN(Stmt s, db.Prepare("INSERT INTO meta (key, value) VALUES (?, ?)"));
  auto meta = OptionsToMeta(library.options());
  meta["schema_version"] = std::to_string(kMotionDatabaseSchemaVersion);
  for (const auto& [k, v] : meta) {
    BindText(s.get(), 1, k);
    BindText(s.get(), 2, v);
    MOCAP_RETURN_IF_ERROR(db.Step(s.get()));
  }
  return Status::Ok();
}

// The motions, their trajectories and their labels; a motion's id is its index.
Status WriteMotions(Database& db, const MotionLibrary& library) {
  MOCAP_ASSIGN_OR_RETURN(Stmt motion, db.Prepare("INSERT INTO motions (id, name, source, "
                                                 "frame_rate_hz, num_frames) VALUES (?,?,?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(Stmt trajectory, db.Prepare("INSERT INTO trajectories (motion_id, part, "
                                                     "positions_m) VALUES (?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(Stmt label, db.Prepare("INSERT INTO labels (motion_id, begin_frame, "
                                                "end_frame, name) VALUES (?,?,?,?)"));
  for (std::size_t m = 0; m < library.motions().size(); ++m) {
    const MotionTrajectories& t = library.motions()[m];
    sqlite3_bind_int64(motion.get(), 1, static_cast<long long>(m));
    BindText(motion.get(), 2, t.name);
    BindText(motion.get(), 3, t.source);
    sqlite3_bind_double(motion.get(), 4, t.frame_rate_hz);
    sqlite3_bind_int(motion.get(), 5, t.num_frames);
    MOCAP_RETURN_IF_ERROR(db.Step(motion.get()));
    for (int p = 0; p < kNumBodyParts; ++p) {
      const PointSequence& points = t.parts[p];
      if (points.rows() == 0) continue;
      sqlite3_bind_int64(trajectory.get(), 1, static_cast<long long>(m));
      BindText(trajectory.get(), 2, std::string(BodyPartName(static_cast<BodyPart>(p))));
      sqlite3_bind_blob(trajectory.get(), 3, points.data(),
                        static_cast<int>(points.size() * sizeof(double)), SQLITE_TRANSIENT);
      MOCAP_RETURN_IF_ERROR(db.Step(trajectory.get()));
    }
    for (const LabelInterval& l : t.labels) {
      sqlite3_bind_int64(label.get(), 1, static_cast<long long>(m));
      sqlite3_bind_int(label.get(), 2, l.frames.begin);
      sqlite3_bind_int(label.get(), 3, l.frames.end);
      BindText(label.get(), 4, l.name);
      MOCAP_RETURN_IF_ERROR(db.Step(label.get()));
    }
  }
  return Status::Ok();
}

// The insert statements of one part model's tables.
struct PartStatements {
  Stmt part;
  Stmt segment;
  Stmt primitive;
  Stmt transition;
  Stmt reference;
};

// One part model: its row, segments, primitives, transitions and the frames
// of each symbol under each label (the reference motions).
Status WritePartModel(Database& db, const MotionLibrary& library, std::size_t position,
                      PartStatements& st) {
  const PartModel& model = library.parts()[position];
  const std::string name(BodyPartName(model.part));
  BindText(st.part.get(), 1, name);
  sqlite3_bind_int(st.part.get(), 2, static_cast<int>(position));
  sqlite3_bind_double(st.part.get(), 3, model.threshold);
  sqlite3_bind_int(st.part.get(), 4, model.num_symbols);
  MOCAP_RETURN_IF_ERROR(db.Step(st.part.get()));
  std::map<std::pair<std::string, int>, long long> reference_frames;
  for (std::size_t k = 0; k < model.segments.size(); ++k) {
    const LibrarySegment& s = model.segments[k];
    BindText(st.segment.get(), 1, name);
    sqlite3_bind_int(st.segment.get(), 2, static_cast<int>(k));
    sqlite3_bind_int64(st.segment.get(), 3, s.motion);
    sqlite3_bind_int(st.segment.get(), 4, s.frames.begin);
    sqlite3_bind_int(st.segment.get(), 5, s.frames.end);
    sqlite3_bind_int(st.segment.get(), 6, s.symbol);
    MOCAP_RETURN_IF_ERROR(db.Step(st.segment.get()));
    for (const LabelInterval& l : library.motions()[s.motion].labels) {
      const int overlap =
          std::min(l.frames.end, s.frames.end) - std::max(l.frames.begin, s.frames.begin);
      if (overlap > 0) reference_frames[{l.name, s.symbol}] += overlap;
    }
  }
  for (int symbol = 0; symbol < model.num_symbols; ++symbol) {
    BindText(st.primitive.get(), 1, name);
    sqlite3_bind_int(st.primitive.get(), 2, symbol);
    sqlite3_bind_int(st.primitive.get(), 3, model.medoid_of_symbol[symbol]);
    MOCAP_RETURN_IF_ERROR(db.Step(st.primitive.get()));
  }
  for (const auto& [arc, count] : model.transitions) {
    BindText(st.transition.get(), 1, name);
    sqlite3_bind_int(st.transition.get(), 2, arc.first);
    sqlite3_bind_int(st.transition.get(), 3, arc.second);
    sqlite3_bind_int(st.transition.get(), 4, count);
    MOCAP_RETURN_IF_ERROR(db.Step(st.transition.get()));
  }
  for (const auto& [key, frames] : reference_frames) {
    BindText(st.reference.get(), 1, key.first);
    BindText(st.reference.get(), 2, name);
    sqlite3_bind_int(st.reference.get(), 3, key.second);
    sqlite3_bind_int64(st.reference.get(), 4, frames);
    MOCAP_RETURN_IF_ERROR(db.Step(st.reference.get()));
  }
  return Status::Ok();
}

Status WritePartModels(Database& db, const MotionLibrary& library) {
  PartStatements st;
  MOCAP_ASSIGN_OR_RETURN(st.part, db.Prepare("INSERT INTO parts (part, position, threshold, "
                                             "num_symbols) VALUES (?,?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(st.segment, db.Prepare("INSERT INTO segments (part, ordinal, "
                                                "motion_id, begin_frame, end_frame, symbol) "
                                                "VALUES (?,?,?,?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(st.primitive, db.Prepare("INSERT INTO primitives (part, symbol, "
                                                  "medoid_ordinal) VALUES (?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(st.transition, db.Prepare("INSERT INTO transitions (part, "
                                                   "from_symbol, to_symbol, count) "
                                                   "VALUES (?,?,?,?)"));
  MOCAP_ASSIGN_OR_RETURN(st.reference, db.Prepare("INSERT INTO reference_symbols (name, part, "
                                                  "symbol, frames) VALUES (?,?,?,?)"));
  for (std::size_t p = 0; p < library.parts().size(); ++p) {
    MOCAP_RETURN_IF_ERROR(WritePartModel(db, library, p, st));
  }
  return Status::Ok();
}

// Replaces the whole content with `library` (inside the caller's transaction).
Status WriteLibrary(Database& db, const MotionLibrary& library) {
  MOCAP_RETURN_IF_ERROR(db.Exec(kSchema));
  MOCAP_RETURN_IF_ERROR(db.Exec(
      "DELETE FROM meta; DELETE FROM motions; DELETE FROM trajectories; DELETE FROM labels; "
      "DELETE FROM parts; DELETE FROM segments; DELETE FROM primitives; "
      "DELETE FROM transitions; DELETE FROM reference_symbols;"));
  MOCAP_RETURN_IF_ERROR(WriteMeta(db, library));
  MOCAP_RETURN_IF_ERROR(WriteMotions(db, library));
  return WritePartModels(db, library);
}

}  // namespace

Status SaveMotionLibrary(const std::filesystem::path& path, const MotionLibrary& library) {
  MOCAP_ASSIGN_OR_RETURN(Database db, Database::Open(path, /*create=*/true));
  MOCAP_RETURN_IF_ERROR(db.CheckVersion(/*allow_new=*/true));
  MOCAP_RETURN_IF_ERROR(db.Exec("BEGIN IMMEDIATE"));
  // Everything WriteLibrary does either commits whole or is rolled back.
  const Status written = WriteLibrary(db, library);
  if (!written.ok()) {
    (void)db.Exec("ROLLBACK");
    return written;
  }
  return db.Exec("COMMIT");
}

}  // namespace mocap::analysis
