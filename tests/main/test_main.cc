// gtest main that seeds every random generator, so tests are deterministic.
#include <cstdlib>
#include <random>

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  std::srand(20261213);
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::GTEST_FLAG(random_seed) = 1;
  return RUN_ALL_TESTS();
}
