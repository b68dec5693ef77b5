// The Randomizer (thesis 4.4.1) gives the same sequence on every platform: its raw outputs,
// integer and double mappings are pinned to values computed independently (a Python transcript
// of xoshiro256** seeded by splitmix64), and its draws are counted.
#include "server/core/understand/randomizer.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

namespace marrt {
namespace {

TEST(Randomizer, RawSequenceIsPinnedForSeedZero) {
  Randomizer rng(0);
  EXPECT_EQ(rng.Next(), 0x99ec5f36cb75f2b4ULL);
  EXPECT_EQ(rng.Next(), 0xbf6e1f784956452aULL);
  EXPECT_EQ(rng.Next(), 0x1a5f849d4933e6e0ULL);
  EXPECT_EQ(rng.Next(), 0x6aa594f1262d2d2cULL);
}

TEST(Randomizer, RawSequenceIsPinnedForSeed42) {
  Randomizer rng(42);
  EXPECT_EQ(rng.Next(), 0x15780b2e0c2ec716ULL);
  EXPECT_EQ(rng.Next(), 0x6104d9866d113a7eULL);
  EXPECT_EQ(rng.Next(), 0xae17533239e499a1ULL);
  EXPECT_EQ(rng.Next(), 0xecb8ad4703b360a1ULL);
}

TEST(Randomizer, UniformIntIsPinned) {
  Randomizer rng(42);
  std::vector<uint64_t> values;
  for (int i = 0; i < 5; ++i) values.push_back(rng.UniformInt(10));
  EXPECT_EQ(values, (std::vector<uint64_t>{2, 2, 9, 3, 6}));
}

TEST(Randomizer, UniformDoubleIsPinnedToTheTop53Bits) {
  Randomizer rng(7);
  EXPECT_DOUBLE_EQ(rng.UniformDouble(), 0.7005764821796896);
  EXPECT_DOUBLE_EQ(rng.UniformDouble(), 0.2787512294737843);
  EXPECT_DOUBLE_EQ(rng.UniformDouble(), 0.8396274618764198);
  Randomizer again(42);
  EXPECT_EQ(again.UniformDouble(), static_cast<double>(0x15780b2e0c2ec716ULL >> 11) * 0x1.0p-53);
}

TEST(Randomizer, UniformDoubleStaysInTheHalfOpenUnitInterval) {
  Randomizer rng(3);
  for (int i = 0; i < 100000; ++i) {
    const double u = rng.UniformDouble();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

TEST(Randomizer, UniformIntIsUniformOverSmallRanges) {
  Randomizer rng(11);
  std::array<int, 6> counts{};
  constexpr int kDraws = 60000;
  for (int i = 0; i < kDraws; ++i) ++counts[rng.UniformInt(6)];
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - kDraws / 6.0) * (c - kDraws / 6.0) / (kDraws / 6.0);
  EXPECT_LT(chi2, 20.5);  // 5 degrees of freedom, p = 0.001
}

TEST(Randomizer, UniformIntRejectsTheBiasedDrawsOfHugeRanges) {
  // For n = 2^63 + 1, 2^64 mod n = 2^63 − 1: about half of the raw draws are rejected.
  Randomizer rng(5);
  const uint64_t n = (1ULL << 63) + 1;
  for (int i = 0; i < 1000; ++i) ASSERT_LT(rng.UniformInt(n), n);
  EXPECT_GT(rng.draws(), 1500);
  EXPECT_EQ(Randomizer(5).UniformInt(1), 0u);
}

TEST(Randomizer, CountsDrawsAndReseedRestartsTheSequence) {
  Randomizer rng(9);
  EXPECT_EQ(rng.draws(), 0);
  const uint64_t first = rng.Next();
  rng.UniformInt(100);
  rng.UniformDouble();
  EXPECT_EQ(rng.draws(), 3);
  rng.Reseed(9);
  EXPECT_EQ(rng.draws(), 0);
  EXPECT_EQ(rng.Next(), first);
}

TEST(Randomizer, ShuffleIsASeededPermutation) {
  std::vector<int> a(50), b(50);
  std::iota(a.begin(), a.end(), 0);
  std::iota(b.begin(), b.end(), 0);
  Randomizer r1(123), r2(123);
  r1.Shuffle(a);
  r2.Shuffle(b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(r1.draws(), 49);
  std::vector<int> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> identity(50);
  std::iota(identity.begin(), identity.end(), 0);
  EXPECT_EQ(sorted, identity);
  EXPECT_NE(a, identity);
}

}  // namespace
}  // namespace marrt
