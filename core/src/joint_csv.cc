#include "mocap/core/joint_csv.h"

#include <cmath>
#include <cstdio>
#include <functional>

#include "mocap/core/file_io.h"
#include "mocap/core/time.h"

namespace mocap {
namespace {

// Calls `flush` with the text whenever it reaches about 1 MiB, and at the end.
Status VisitCsv(const JointTrajectories& t, const std::function<Status(std::string*)>& flush) {
  std::string csv = "frame,time_s";
  for (const std::string& name : t.joint_names) {
    csv += "," + name + "_x," + name + "_y," + name + "_z";
  }
  csv += '\n';
  char buffer[32];
  for (int f = 0; f < t.num_frames(); ++f) {
    std::snprintf(buffer, sizeof(buffer), "%.6f", SampleTime(f, t.frame_rate_hz).count());
    csv += std::to_string(f) + ',' + buffer;
    for (Eigen::Index c = 0; c < t.positions_m.cols(); ++c) {
      const double v = t.positions_m(f, c);
      csv += ',';
      if (std::isfinite(v)) {  // missing samples are empty cells
        std::snprintf(buffer, sizeof(buffer), "%.9g", v);
        csv += buffer;
      }
    }
    csv += '\n';
    if (csv.size() >= (1u << 20)) MOCAP_RETURN_IF_ERROR(flush(&csv));
  }
  return flush(&csv);
}

}  // namespace

Status WriteJointTrajectoriesCsv(const JointTrajectories& trajectories,
                                 const std::filesystem::path& path) {
  MOCAP_ASSIGN_OR_RETURN(AtomicFileWriter file, AtomicFileWriter::Open(path));
  MOCAP_RETURN_IF_ERROR(VisitCsv(trajectories, [&file](std::string* text) {
    const Status written = file.Write(*text);
    text->clear();
    return written;
  }));
  return file.Commit();
}

std::string FormatJointTrajectoriesCsv(const JointTrajectories& trajectories) {
  std::string out;
  const Status ok = VisitCsv(trajectories, [&out](std::string* text) {
    out += *text;
    text->clear();
    return Status::Ok();
  });
  MOCAP_CHECK(ok.ok(), "formatting in memory cannot fail");
  return out;
}

}  // namespace mocap
