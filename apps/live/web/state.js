// The page's own state, exposed as window.mocapConsole for tests and for
// looking around in the devtools. Updated in place, so a reference taken
// once stays current.

export const MAX_REPLIES = 20;
export const MAX_ERRORS = 50;

export function createState() {
  return {
    connected: false,
    connection: { state: 'connecting', retryInMs: 0 },
    hello: null,
    lastStatus: null,
    lastFrame: null,
    takes: [],
    lastReport: { calibrate: null, floor: null },
    cameraTiles: [],
    view: {
      markersShown: 0, labelledShown: 0, bodyMarkersShown: 0, bonesShown: 0, trailsShown: 0, trailSegments: 0,
      bodiesShown: 0, bodiesTracked: 0, fps: 0,
    },
    selection: null, // {position_m: [x, y, z], body}: the marker picked in the 3-D view
    lastRigidBodyDefined: null, // the last rigid_body_defined message
    playback: { take: null, frame: 0, frames: 0, playing: false },
    replies: [],
    errors: [],
    framesReceived: 0,
    framesDropped: 0, // marker entries the page rejected (protocol.js)
    bodiesDropped: 0, // rigid body entries of frames the page rejected
  };
}

export function pushBounded(list, item, max) {
  list.push(item);
  if (list.length > max) list.splice(0, list.length - max);
}
