#include "common/random.h"

namespace dca {

uint64_t Mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

uint64_t HashSeed(Stream stream, std::initializer_list<uint64_t> inputs) {
  uint64_t h = Mix64(static_cast<uint64_t>(stream));
  for (uint64_t v : inputs) {
    h = Mix64(h ^ Mix64(v));
  }
  return h;
}

uint64_t Rng::NextU64() {
  state_ += 0x9e3779b97f4a7c15ULL;
  uint64_t z = state_;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double Rng::NextDouble() {
  return static_cast<double>(NextU64() >> 11) * 0x1.0p-53;
}

uint64_t Rng::NextBelow(uint64_t n) {
  // Rejection keeps the result exactly uniform.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x;
  do {
    x = NextU64();
  } while (x >= limit);
  return x % n;
}

int Rng::Binomial(int trials, double p) {
  int successes = 0;
  for (int i = 0; i < trials; ++i) {
    successes += NextDouble() < p;
  }
  return successes;
}

double UniformDraw(Stream stream, std::initializer_list<uint64_t> inputs) {
  return Rng(HashSeed(stream, inputs)).NextDouble();
}

}  // namespace dca

#include "common/match.h"

namespace dca {

uint64_t GameSeed(uint64_t run_seed, int opponent, int game_index) {
  return HashSeed(Stream::kGameSeed,
                  {run_seed, static_cast<uint64_t>(opponent), static_cast<uint64_t>(game_index)}) &
         0x7fffffffULL;
}

uint64_t TestGameSeed(uint64_t run_seed, int test, int opponent, int game_index) {
  return HashSeed(Stream::kTestGameSeed,
                  {run_seed, static_cast<uint64_t>(test), static_cast<uint64_t>(opponent),
                   static_cast<uint64_t>(game_index)}) &
         0x7fffffffULL;
}

}  // namespace dca
