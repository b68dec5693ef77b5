// The tracker's phase (thesis 4.3–4.4: the Tracker waits for a reference frame, then for
// parallax enough to initialise a map, then tracks it; 4.4.7: a lost map is relocalised into or
// replaced), and how the next map it initialises begins. TrackingPipeline holds one of each;
// every change of phase goes through NextPhase, so the transitions below are all there are
// (docs/architecture.md draws them):
//
//   kNoReference  --reference taken-->    kInitializing  --map initialised--> kTracking
//   kInitializing --reference refused-->  kNoReference   (its features ran out, none to take)
//   kTracking     --lost-->               kNoReference   (then a new reference is taken at once)
//   any but kJoining --shot boundary-->   kNoReference;  kJoining stays kJoining
//   any           --relocalised-->        kTracking      (own map, an archived one, a joined one)
//   any           --reset-->              kNoReference;  a new camera --join--> kJoining
#pragma once

namespace marrt {

enum class TrackerPhase {
  kNoReference,   // no reference frame yet (or it had too few features)
  kInitializing,  // a reference frame is taken; waiting for parallax enough to initialise
  kTracking,      // a map is initialised and the frame's pose comes from PnP on its points
  kJoining,       // a camera joining another's map: waits to relocalise into it, no map of its own
};

enum class TrackerEvent {
  kReferenceTaken,
  kReferenceRefused,
  kMapInitialized,
  kLost,
  kShotBoundary,
  kRelocalized,
  kReset,
  kJoin,
};

// How the map the tracker initialises next begins, which decides its state on initialisation.
enum class MapOrigin {
  kFirst,      // the first map of the world frame: TRACKING
  kNewWorld,   // after a shot boundary or a broken orientation chain, a fresh world frame: NEW_MAP
  kAfterLoss,  // after a loss, chained to the last pose (frames LOST until then): NEW_MAP
};

// The phase after `event` in `phase`; an event the phase cannot take (kMapInitialized outside
// kInitializing, a reference while joining) leaves it unchanged.
TrackerPhase NextPhase(TrackerPhase phase, TrackerEvent event);
// Whether `event` changes `phase` as the table above says (NextPhase's precondition).
bool PhaseTakes(TrackerPhase phase, TrackerEvent event);

const char* TrackerPhaseName(TrackerPhase phase);
const char* TrackerEventName(TrackerEvent event);

}  // namespace marrt
