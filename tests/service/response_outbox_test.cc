// The response queue of a server stream (response_outbox.h): bounded, the oldest answer dropped
// first, but never a map delta: answers without one go first, and a delta that must go is merged
// into the next, so that a client applying the deltas it receives still holds the server's map.
#include "server/service/response_outbox.h"

#include <map>

#include <gtest/gtest.h>

namespace marrt {
namespace {

v1::TrackResponse Answer(uint64_t sequence) {
  v1::TrackResponse r;
  r.set_client_sequence(sequence);
  r.set_state(v1::TRACKING_STATE_TRACKING);
  return r;
}

v1::TrackResponse WithMap(uint64_t sequence, std::vector<uint64_t> set, std::vector<uint64_t> removed, double x) {
  v1::TrackResponse r = Answer(sequence);
  for (uint64_t id : set) {
    v1::MapPoint* p = r.mutable_map()->add_points();
    p->set_point_id(id);
    p->mutable_position()->set_x(x);
  }
  for (uint64_t id : removed) r.mutable_map()->add_removed_point_ids(id);
  r.mutable_map()->set_total_points(static_cast<uint32_t>(100 + sequence));
  return r;
}

std::vector<uint64_t> Drain(ResponseOutbox* outbox, std::vector<v1::TrackResponse>* written = nullptr) {
  std::vector<uint64_t> sequences;
  while (const v1::TrackResponse* next = outbox->StartNext()) {
    sequences.push_back(next->client_sequence());
    if (written != nullptr) written->push_back(*next);
    outbox->WriteDone();
  }
  return sequences;
}

TEST(ResponseOutbox, DropsTheOldestAnswerWithoutAMapFirst) {
  ResponseOutbox outbox(3);
  EXPECT_FALSE(outbox.Push(WithMap(1, {7}, {}, 1.0)));
  EXPECT_FALSE(outbox.Push(Answer(2)));
  EXPECT_FALSE(outbox.Push(Answer(3)));
  EXPECT_TRUE(outbox.Push(Answer(4)));  // 2 goes, not 1
  EXPECT_EQ(Drain(&outbox), (std::vector<uint64_t>{1, 3, 4}));
}

TEST(ResponseOutbox, MergesADroppedMapDeltaIntoTheNextSoTheCopyStaysExact) {
  ResponseOutbox outbox(2);
  outbox.Push(WithMap(1, {1, 2, 3}, {}, 1.0));
  outbox.Push(WithMap(2, {2, 4}, {3}, 2.0));            // moves 2, adds 4, removes 3
  EXPECT_TRUE(outbox.Push(WithMap(3, {5}, {4}, 3.0)));  // 1 goes, merged into 2
  std::vector<v1::TrackResponse> written;
  EXPECT_EQ(Drain(&outbox, &written), (std::vector<uint64_t>{2, 3}));
  std::map<uint64_t, double> copy;  // what a client applying the two deltas holds
  for (const v1::TrackResponse& r : written) {
    for (uint64_t id : r.map().removed_point_ids()) copy.erase(id);
    for (const v1::MapPoint& p : r.map().points()) copy[p.point_id()] = p.position().x();
  }
  EXPECT_EQ(copy, (std::map<uint64_t, double>{{1, 1.0}, {2, 2.0}, {5, 3.0}}));
  EXPECT_EQ(written[0].map().total_points(), 102u);  // the newer delta's totals
}

TEST(ResponseOutbox, MergeLetsTheNewerMentionWin) {
  v1::MapUpdate older = WithMap(1, {1, 2}, {9}, 1.0).map();
  v1::MapUpdate newer = WithMap(2, {9}, {1}, 2.0).map();
  MergeMapUpdate(older, &newer);
  ASSERT_EQ(newer.points_size(), 2);
  EXPECT_EQ(newer.points(0).point_id(), 2u);  // from the older, untouched
  EXPECT_EQ(newer.points(1).point_id(), 9u);  // re-added by the newer
  EXPECT_EQ(newer.points(1).position().x(), 2.0);
  ASSERT_EQ(newer.removed_point_ids_size(), 1);
  EXPECT_EQ(newer.removed_point_ids(0), 1u);
}

}  // namespace
}  // namespace marrt
