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
    view: { markersShown: 0, labelledShown: 0, bonesShown: 0, trailsShown: 0, trailSegments: 0, fps: 0 },
    playback: { take: null, frame: 0, frames: 0, playing: false },
    replies: [],
    errors: [],
    framesReceived: 0,
    framesDropped: 0, // marker entries the page rejected (protocol.js)
  };
}

export function pushBounded(list, item, max) {
  list.push(item);
  if (list.length > max) list.splice(0, list.length - max);
}
