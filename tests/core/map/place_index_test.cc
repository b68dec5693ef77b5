// The place index (server/core/map/place_index.h): a vocabulary learnt from descriptors
// recognises a set of descriptors it indexed, and a noisy view of it (bits flipped, some
// descriptors lost, others added), among other places; removal; the options' checks.
#include "server/core/map/place_index.h"
#include "server/core/util/splitmix64.h"

#include <cstdint>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace marrt {
namespace {

using ::testing::HasSubstr;

// Descriptors of one "place": random 256-bit strings drawn around a few cluster centres, the
// way the corners of one scene resemble each other.
cv::Mat Place(uint64_t seed, int rows) {
  uint64_t rng = seed;
  cv::Mat out(rows, 32, CV_8U);
  for (int r = 0; r < rows; ++r) {
    for (int b = 0; b < 32; ++b) out.at<uint8_t>(r, b) = static_cast<uint8_t>(NextSplitMix64(&rng));
  }
  return out;
}

// The same place seen again: each descriptor with `flips` random bits flipped, a tenth of them
// lost and as many new ones.
cv::Mat SeenAgain(const cv::Mat& place, uint64_t seed, int flips) {
  uint64_t rng = seed;
  cv::Mat out;
  for (int r = 0; r < place.rows; ++r) {
    if (NextSplitMix64(&rng) % 10 == 0) continue;
    cv::Mat row = place.row(r).clone();
    for (int f = 0; f < flips; ++f) {
      const int bit = static_cast<int>(NextSplitMix64(&rng) % 256);
      row.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
    }
    out.push_back(row);
  }
  out.push_back(Place(seed ^ 0xABCDEFull, place.rows / 10));
  return out;
}

TEST(PlaceIndex, RecognisesANoisyViewOfAPlaceAmongOthers) {
  constexpr int kPlaces = 30, kRows = 150;
  std::vector<cv::Mat> places;
  cv::Mat training;
  for (int p = 0; p < kPlaces; ++p) {
    places.push_back(Place(1000 + p, kRows));
    if (p < 8) training.push_back(places.back());  // learnt from the first few, as the closer does
  }
  PlaceIndex index(PlaceVocabulary::Train(training, PlaceVocabularyOptions()));
  EXPECT_GT(index.vocabulary().num_words(), 100);
  for (int p = 0; p < kPlaces; ++p) index.Add(static_cast<uint64_t>(p + 1), places[p]);
  ASSERT_EQ(index.size(), kPlaces);

  int first = 0;
  double margin_sum = 0.0;
  for (int p = 0; p < kPlaces; ++p) {
    const std::vector<PlaceMatch> matches = index.Query(index.Describe(SeenAgain(places[p], 77 + p, 12)), 3);
    ASSERT_GE(matches.size(), 2u);
    first += matches[0].keyframe_id == static_cast<uint64_t>(p + 1);
    margin_sum += matches[0].score - matches[1].score;
  }
  std::printf("noisy views ranked first: %d of %d, mean score margin %.3f\n", first, kPlaces, margin_sum / kPlaces);
  EXPECT_EQ(first, kPlaces);

  // Itself scores 1; removed, it is not found any more.
  const PlaceIndex::BowVector self = index.Describe(places[3]);
  EXPECT_NEAR(PlaceIndex::Score(self, self), 1.0, 1e-9);
  const std::vector<PlaceMatch> exact = index.Query(self, 1);
  ASSERT_EQ(exact.size(), 1u);
  EXPECT_EQ(exact[0].keyframe_id, 4u);
  EXPECT_NEAR(exact[0].score, 1.0, 1e-9);
  index.Remove(4);
  EXPECT_FALSE(index.Contains(4));
  for (const PlaceMatch& m : index.Query(self, kPlaces)) EXPECT_NE(m.keyframe_id, 4u);
}

TEST(PlaceIndex, TrainingIsDeterministic) {
  const cv::Mat data = Place(5, 600);
  const PlaceVocabulary a = PlaceVocabulary::Train(data, PlaceVocabularyOptions());
  const PlaceVocabulary b = PlaceVocabulary::Train(data, PlaceVocabularyOptions());
  ASSERT_EQ(a.num_words(), b.num_words());
  for (int r = 0; r < data.rows; ++r) EXPECT_EQ(a.Word(data.ptr<uint8_t>(r)), b.Word(data.ptr<uint8_t>(r)));
}

TEST(PlaceVocabularyOptions, CheckNamesTheBadField) {
  PlaceVocabularyOptions o;
  o.branching = 1;
  EXPECT_THAT(o.Check().message(), HasSubstr("branching"));
  o = PlaceVocabularyOptions();
  o.depth = 0;
  EXPECT_THAT(o.Check().message(), HasSubstr("depth"));
  EXPECT_TRUE(PlaceVocabularyOptions().Check().ok());
}

}  // namespace
}  // namespace marrt
