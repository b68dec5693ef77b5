#include "server/core/pipeline/tracker_phase.h"

namespace marrt {

bool PhaseTakes(TrackerPhase phase, TrackerEvent event) {
  switch (event) {
    case TrackerEvent::kReferenceTaken:
    case TrackerEvent::kReferenceRefused: return phase != TrackerPhase::kJoining;
    case TrackerEvent::kMapInitialized: return phase == TrackerPhase::kInitializing;
    case TrackerEvent::kLost: return phase == TrackerPhase::kTracking;
    case TrackerEvent::kShotBoundary:
    case TrackerEvent::kRelocalized:
    case TrackerEvent::kReset:
    case TrackerEvent::kJoin: return true;
  }
  return false;
}

TrackerPhase NextPhase(TrackerPhase phase, TrackerEvent event) {
  if (!PhaseTakes(phase, event)) return phase;
  switch (event) {
    case TrackerEvent::kReferenceTaken: return TrackerPhase::kInitializing;
    case TrackerEvent::kReferenceRefused:
    case TrackerEvent::kLost:
    case TrackerEvent::kReset: return TrackerPhase::kNoReference;
    case TrackerEvent::kShotBoundary: return phase == TrackerPhase::kJoining ? phase : TrackerPhase::kNoReference;
    case TrackerEvent::kMapInitialized:
    case TrackerEvent::kRelocalized: return TrackerPhase::kTracking;
    case TrackerEvent::kJoin: return TrackerPhase::kJoining;
  }
  return phase;
}

const char* TrackerPhaseName(TrackerPhase phase) {
  switch (phase) {
    case TrackerPhase::kNoReference: return "no_reference";
    case TrackerPhase::kInitializing: return "initializing";
    case TrackerPhase::kTracking: return "tracking";
    case TrackerPhase::kJoining: return "joining";
  }
  return "unknown";
}

const char* TrackerEventName(TrackerEvent event) {
  switch (event) {
    case TrackerEvent::kReferenceTaken: return "reference_taken";
    case TrackerEvent::kReferenceRefused: return "reference_refused";
    case TrackerEvent::kMapInitialized: return "map_initialized";
    case TrackerEvent::kLost: return "lost";
    case TrackerEvent::kShotBoundary: return "shot_boundary";
    case TrackerEvent::kRelocalized: return "relocalized";
    case TrackerEvent::kReset: return "reset";
    case TrackerEvent::kJoin: return "join";
  }
  return "unknown";
}

}  // namespace marrt
