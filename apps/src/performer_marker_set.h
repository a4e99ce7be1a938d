// The simulated performer's marker set as the reconstruct module models it
// (simulators may not depend on reconstruct, so the apps translate).
#pragma once

#include "mocap/reconstruct/marker_set.h"
#include "mocap/simulators/performer.h"

namespace mocap::apps {

inline reconstruct::MarkerSet MarkerSetOfPerformer(const simulators::Performer& performer,
                                                   Axis up_axis) {
  reconstruct::MarkerSet set;
  set.name = "mocap performer, " + std::to_string(performer.markers.size()) + " markers";
  set.skeleton = performer.skeleton;
  set.up_axis = up_axis;
  for (const simulators::MarkerAttachment& marker : performer.markers) {
    set.markers.push_back(
        {marker.name, marker.segment, marker.offset_in_segment_m, marker.diameter_m});
  }
  return set;
}

}  // namespace mocap::apps
