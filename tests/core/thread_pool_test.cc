#include "modules/core/thread_pool.h"

#include <atomic>
#include <set>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/limits.h"

namespace retrotrack {
namespace {

TEST(ThreadPool, GlobalCountAboveTheLimitIsRefused) {
  // Refused before the pool exists or not: 100000 threads would take minutes
  // to start.
  try {
    SetGlobalThreadCount(kMaxThreads + 1);
    ADD_FAILURE() << "no exception";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("threads: 1025 worker threads"),
              std::string::npos)
        << e.what();
  }
}

TEST(ThreadPool, EveryIndexRunsOnceAndSlotsAreExclusive) {
  ThreadPool pool(3);
  ASSERT_EQ(pool.num_threads(), 3);
  std::vector<std::atomic<int>> runs(1000);
  std::vector<std::atomic<int>> busy(pool.num_threads());
  std::atomic<int> clashes{0};
  for (int round = 0; round < 20; ++round) {
    pool.ParallelFor(1000, [&](int i, int slot) {
      ASSERT_GE(slot, 0);
      ASSERT_LT(slot, pool.num_threads());
      if (busy[slot].fetch_add(1) != 0) ++clashes;
      ++runs[i];
      busy[slot].fetch_sub(1);
    });
  }
  for (const auto& r : runs) EXPECT_EQ(r.load(), 20);
  EXPECT_EQ(clashes.load(), 0);
}

// Nested in a parallel loop (8 outer indices) and in a serial one (1).
TEST(ThreadPool, NestedLoopsRunSeriallyOnTheOuterSlot) {
  ThreadPool pool(2);
  for (int outer_n : {8, 1}) {
    std::atomic<int> total{0}, wrong_slot{0};
    pool.ParallelFor(outer_n, [&](int, int outer) {
      pool.ParallelFor(5, [&](int, int inner) {
        ++total;
        if (inner != outer) ++wrong_slot;
      });
    });
    EXPECT_EQ(total.load(), 5 * outer_n);
    EXPECT_EQ(wrong_slot.load(), 0);
  }
}

TEST(ThreadPool, TheFirstExceptionIsRethrownAfterTheOthersFinish) {
  ThreadPool pool(2);
  std::atomic<int> done{0};
  EXPECT_THROW(pool.ParallelFor(100,
                                [&](int i, int) {
                                  if (i == 7) throw std::runtime_error("frame 7");
                                  ++done;
                                }),
               std::runtime_error);
  EXPECT_LT(done.load(), 100);
  // The pool is usable afterwards.
  std::atomic<int> again{0};
  pool.ParallelFor(10, [&](int, int) { ++again; });
  EXPECT_EQ(again.load(), 10);
}

TEST(ThreadPool, OneThreadRunsOnTheCaller) {
  ThreadPool pool(1);
  EXPECT_EQ(pool.num_threads(), 1);
  std::set<int> slots;
  pool.ParallelFor(4, [&](int, int slot) { slots.insert(slot); });
  EXPECT_EQ(slots, std::set<int>{0});
}

TEST(Check, InvariantsAndOptionsNameWhatFailed) {
  try {
    THROW_CHECK_LT(3, 2);
    FAIL();
  } catch (const InternalError& e) {
    EXPECT_NE(std::string(e.what()).find("3 < 2 (3 vs 2)"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("thread_pool_test.cc"), std::string::npos);
  }
  const double gate_px = -1.0;
  try {
    CHECK_OPTION("IdentifyOptions.match", gate_px, gate_px > 0);
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_EQ(std::string(e.what()),
              "IdentifyOptions.match.gate_px = -1 is out of range (needs gate_px > 0)");
  }
}

}  // namespace
}  // namespace retrotrack
