// The tracker's phase table (tracker_phase.h): each event from each phase goes where the table
// says, and events a phase cannot take leave it as it was.
#include "server/core/pipeline/tracker_phase.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

using P = TrackerPhase;
using E = TrackerEvent;

TEST(TrackerPhase, FollowsTheTable) {
  EXPECT_EQ(NextPhase(P::kNoReference, E::kReferenceTaken), P::kInitializing);
  EXPECT_EQ(NextPhase(P::kNoReference, E::kReferenceRefused), P::kNoReference);
  EXPECT_EQ(NextPhase(P::kInitializing, E::kReferenceTaken), P::kInitializing);  // a new reference
  EXPECT_EQ(NextPhase(P::kInitializing, E::kReferenceRefused), P::kNoReference);
  EXPECT_EQ(NextPhase(P::kInitializing, E::kMapInitialized), P::kTracking);
  EXPECT_EQ(NextPhase(P::kTracking, E::kLost), P::kNoReference);
  for (P p : {P::kNoReference, P::kInitializing, P::kTracking}) {
    EXPECT_EQ(NextPhase(p, E::kShotBoundary), P::kNoReference) << TrackerPhaseName(p);
  }
  EXPECT_EQ(NextPhase(P::kJoining, E::kShotBoundary), P::kJoining);  // still waits for the shared map
  for (P p : {P::kNoReference, P::kInitializing, P::kTracking, P::kJoining}) {
    EXPECT_EQ(NextPhase(p, E::kRelocalized), P::kTracking) << TrackerPhaseName(p);
    EXPECT_EQ(NextPhase(p, E::kReset), P::kNoReference) << TrackerPhaseName(p);
    EXPECT_EQ(NextPhase(p, E::kJoin), P::kJoining) << TrackerPhaseName(p);
  }
}

TEST(TrackerPhase, RefusedEventsLeaveThePhase) {
  for (P p : {P::kNoReference, P::kTracking, P::kJoining}) {
    EXPECT_FALSE(PhaseTakes(p, E::kMapInitialized)) << TrackerPhaseName(p);
    EXPECT_EQ(NextPhase(p, E::kMapInitialized), p);
  }
  for (P p : {P::kNoReference, P::kInitializing, P::kJoining}) {
    EXPECT_FALSE(PhaseTakes(p, E::kLost)) << TrackerPhaseName(p);
    EXPECT_EQ(NextPhase(p, E::kLost), p);
  }
  EXPECT_EQ(NextPhase(P::kJoining, E::kReferenceTaken), P::kJoining);  // a joiner takes no reference
  EXPECT_EQ(NextPhase(P::kJoining, E::kReferenceRefused), P::kJoining);
  EXPECT_STREQ(TrackerPhaseName(P::kJoining), "joining");
  EXPECT_STREQ(TrackerEventName(E::kMapInitialized), "map_initialized");
}

}  // namespace
}  // namespace marrt
