// Deterministic randomness. Every draw of dca comes from a hash of named inputs (run seed,
// test index, opponent, game index...), never from a running stream shared between decisions,
// so replaying stored results reproduces every decision. The generator and the distributions
// are our own so results do not depend on the standard library's implementation.
#pragma once

#include <cstdint>
#include <initializer_list>

namespace dca {

// What a draw is for; part of every hash so that two purposes never share numbers.
enum class Stream : uint64_t {
  kAcceptance = 1,    // phase 2 Metropolis draw u_k
  kProposal = 2,      // phase 2 choice among admissible moves
  kGameSeed = 3,      // the seed of game g against opponent o (common random numbers)
  kGoals = 4,         // the surrogate's in-game noise of one job
  kTestGameSeed = 5,  // the seed of game g of one test, without common random numbers
};

// SplitMix64 finaliser: a bijective, well-mixed 64-bit hash.
uint64_t Mix64(uint64_t x);

// Hashes a stream tag and its inputs into one 64-bit value.
uint64_t HashSeed(Stream stream, std::initializer_list<uint64_t> inputs);

// A small, fast generator (SplitMix64) for the numbers of one decision or one game.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t NextU64();
  // Uniform on [0, 1), 53 random bits.
  double NextDouble();
  // Uniform integer on [0, n); n > 0.
  uint64_t NextBelow(uint64_t n);
  // Number of successes of `trials` independent trials with probability p.
  int Binomial(int trials, double p);

 private:
  uint64_t state_;
};

// One uniform number on [0, 1) for (stream, inputs).
double UniformDraw(Stream stream, std::initializer_list<uint64_t> inputs);

}  // namespace dca
