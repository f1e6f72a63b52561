// RNG streams: reference outputs of splitmix64 and xoshiro256**, and
// statistical checks of the derived draws.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "vvc/core/rng.h"

namespace vvc::core {
namespace {

TEST(Rng, SplitMix64MatchesReferenceOutputs) {
  // Vigna's splitmix64.c started at 0.
  std::uint64_t s = 0;
  EXPECT_EQ(SplitMix64(s), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(SplitMix64(s), 0x6e789e6aa1b965f4ULL);
  EXPECT_EQ(SplitMix64(s), 0x06c45d188009454fULL);
  EXPECT_EQ(SplitMix64(s), 0xf88bb8a8724c81ecULL);
}

TEST(Rng, Xoshiro256StarStarMatchesReferenceOutputs) {
  // Reference xoshiro256starstar.c from state {1, 2, 3, 4}.
  Rng rng;
  rng.SetState({1, 2, 3, 4});
  const std::uint64_t expected[] = {
      11520ULL, 0ULL, 1509978240ULL, 1215971899390074240ULL, 1216172134540287360ULL, 607988272756665600ULL};
  for (std::uint64_t e : expected) EXPECT_EQ(rng(), e);
}

TEST(Rng, SeedingIsSplitMixOfSeedAndStreamsDiffer) {
  Rng a(42), b(42), c(43), d(42, 1);
  std::uint64_t sm = 42;
  Rng::State expected;
  for (auto& w : expected) w = SplitMix64(sm);
  EXPECT_EQ(a.GetState(), expected);
  for (int i = 0; i < 100; ++i) {
    const std::uint64_t x = a();
    EXPECT_EQ(x, b());
    EXPECT_NE(x, c());
    EXPECT_NE(x, d());
  }
}

TEST(Rng, StateRoundTrip) {
  Rng a(7);
  for (int i = 0; i < 10; ++i) a();
  Rng b;
  b.SetState(a.GetState());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a(), b());
}

TEST(Rng, Uniform01InRangeWithUniformMoments) {
  Rng rng(1);
  const int n = 400000;
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  // Mean 1/2 (sd 0.2887 / sqrt(n)), second moment 1/3 (sd 0.2981 / sqrt(n)): 5 sigma.
  EXPECT_NEAR(sum / n, 0.5, 5 * 0.2887 / std::sqrt(n));
  EXPECT_NEAR(sum2 / n, 1.0 / 3.0, 5 * 0.2981 / std::sqrt(n));
}

TEST(Rng, UniformIntIsUnbiasedChiSquare) {
  // n = 7 does not divide 2^64: a biased reduction over a small generator
  // would show; with 700k draws the chi-square (6 dof) exceeds 35 with
  // probability ~4e-6.
  Rng rng(2);
  const int k = 7, n = 700000;
  std::vector<int> counts(k, 0);
  for (int i = 0; i < n; ++i) {
    const std::uint64_t x = rng.UniformInt(k);
    ASSERT_LT(x, static_cast<std::uint64_t>(k));
    ++counts[x];
  }
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - n / double(k)) * (c - n / double(k)) / (n / double(k));
  EXPECT_LT(chi2, 35.0);
  // A huge bound exercises the rejection path and stays in range.
  const std::uint64_t big = (1ULL << 63) + 12345;
  for (int i = 0; i < 1000; ++i) EXPECT_LT(rng.UniformInt(big), big);
}

TEST(Rng, NormalHasUnitMomentsAndPairsAreReproducible) {
  Rng rng(3);
  const int n = 400000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.Normal();
    sum += z;
    sum2 += z * z;
    sum4 += z * z * z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(sum2 / n, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(sum4 / n, 3.0, 5 * std::sqrt(96.0 / n));
  Rng a(9), b(9);
  for (int i = 0; i < 11; ++i) EXPECT_EQ(a.Normal(), b.Normal());
}

}  // namespace
}  // namespace vvc::core
