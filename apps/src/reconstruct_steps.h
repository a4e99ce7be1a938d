// `mocap reconstruct`'s arguments and the steps of the command around
// reconstruct::ReconstructTake: the input files, the options, the
// labelling checks and the outputs.
#pragma once

#include <filesystem>
#include <string>

#include "mocap/core/status.h"
#include "mocap/reconstruct/reconstruction.h"

namespace mocap::apps {

struct ReconstructArgs {
  std::string take;
  std::string rig;
  std::string marker_set;
  std::string out_htr;
  std::string trc;
  std::string c3d;
  std::string rigid_bodies;      // "": the take's rigidbodies.yaml, if any
  std::string poses_csv;         // the rigid bodies' poses
  double body_lowpass_hz = 6.0;  // the rigid bodies' offline smoothing (docs/rigid-bodies.md)
  double gate_mm = 8.0;
  double lowpass_hz = 10.0;
  int max_gap_frames = 24;
  bool no_fill = false;
  bool no_skew_compensation = false;
  bool no_skeleton = false;
  bool json = false;
};

// The rig and marker-set files (the take's own unless given, with a note
// on stderr for the take's rig); the outputs checked so that the take and
// the files read are never written over (a mistyped --c3d
// TAKE/detections.bin destroyed the only copy of a capture).
Status ResolveInputs(const ReconstructArgs& args, std::filesystem::path* rig_path,
                     std::filesystem::path* set_path);

reconstruct::ReconstructionOptions OptionsOf(const ReconstructArgs& args);

// No label at all is an error; a set that fits only in part still labels
// something: a warning on stderr, since the outputs then lack markers or
// leave the performer's markers out.
Status CheckLabelling(const reconstruct::ReconstructionResult& r,
                      const std::filesystem::path& set_path);

// The HTR, TRC and C3D files asked for.
Status WriteOutputs(const ReconstructArgs& args, const reconstruct::ReconstructionResult& r);

}  // namespace mocap::apps
