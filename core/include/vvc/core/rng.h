// Seeded random-number streams: xoshiro256** seeded through splitmix64.
//
// Every random decision of the project draws from an Rng whose seed is
// documented where it is made; parallel workers use Rng(base_seed + id)
// (STYLE.md: per-environment seeds `seed + env_id`). Rng(seed, stream) gives
// further independent streams from one seed (stream 0 is Rng(seed)).
//
// Seeding: the 256-bit state is four consecutive outputs of splitmix64
// started at `seed ^ (stream * 0xD1B54A32D192ED03)`. Outputs, Uniform01,
// UniformInt and Normal are defined bit for bit here (no std:: distribution,
// whose results differ between standard libraries), so a run is reproducible
// on any platform. An Rng also satisfies UniformRandomBitGenerator for use
// with <random> (then only as reproducible as that distribution).
//
// Thread-safety: an Rng is a plain value; give each thread its own.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace vvc::core {

// One step of splitmix64 (Vigna): advances `state` and returns its output.
inline std::uint64_t SplitMix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

namespace detail {
__extension__ typedef unsigned __int128 Uint128;  // GCC/Clang extension
}  // namespace detail

class Rng {
 public:
  using result_type = std::uint64_t;
  using State = std::array<std::uint64_t, 4>;

  explicit Rng(std::uint64_t seed = 0, std::uint64_t stream = 0) { Seed(seed, stream); }

  void Seed(std::uint64_t seed, std::uint64_t stream = 0) {
    std::uint64_t sm = seed ^ (stream * 0xD1B54A32D192ED03ULL);
    for (std::uint64_t& word : s_) word = SplitMix64(sm);
    has_spare_normal_ = false;
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }

  // xoshiro256** 1.0.
  result_type operator()() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  std::uint64_t NextU64() { return (*this)(); }

  // Uniform in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }

  // Uniform integer in [0, n) without bias (Lemire's multiply-and-reject);
  // n must be > 0.
  std::uint64_t UniformInt(std::uint64_t n) {
    std::uint64_t x = NextU64();
    detail::Uint128 m = static_cast<detail::Uint128>(x) * n;
    std::uint64_t low = static_cast<std::uint64_t>(m);
    if (low < n) {
      const std::uint64_t threshold = (0 - n) % n;
      while (low < threshold) {
        x = NextU64();
        m = static_cast<detail::Uint128>(x) * n;
        low = static_cast<std::uint64_t>(m);
      }
    }
    return static_cast<std::uint64_t>(m >> 64);
  }

  // Standard normal (Marsaglia's polar method; the second value of each pair
  // is kept for the next call and is part of the state).
  double Normal() {
    if (has_spare_normal_) {
      has_spare_normal_ = false;
      return spare_normal_;
    }
    double u, v, s;
    do {
      u = 2.0 * Uniform01() - 1.0;
      v = 2.0 * Uniform01() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_normal_ = v * f;
    has_spare_normal_ = true;
    return u * f;
  }

  // The generator state, for checkpoints. SetState drops a kept normal value.
  State GetState() const { return s_; }
  void SetState(const State& state) {
    s_ = state;
    has_spare_normal_ = false;
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  State s_{};
  double spare_normal_ = 0.0;
  bool has_spare_normal_ = false;
};

}  // namespace vvc::core
