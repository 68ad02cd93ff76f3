// The one thread pool of retrotrack. Every parallel loop of the project (the
// frame pipeline, the simulator's renders, the benchmarks) runs on
// GlobalThreadPool(): a process holds one set of workers, sized in one place
// by `--threads` (default: the cores).
//
// Usage:
//   SetGlobalThreadCount(threads);  // optional, before first use; 0: all cores
//   std::vector<Workspace> scratch(GlobalThreadPool().num_threads());
//   GlobalThreadPool().ParallelFor(n, [&](int i, int slot) {
//     Work(i, &scratch[slot]);  // slot: this call's thread, for scratch space
//   });
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace retrotrack {

class ThreadPool {
 public:
  // num_threads counts the calling thread: a pool of 1 starts no thread and
  // runs every loop on the caller. 0 or less: std::thread::hardware_concurrency.
  explicit ThreadPool(int num_threads = 0);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls fn(i, slot) for every i in [0, n), on up to num_threads() threads
  // (the caller's among them), and returns when all are done. `slot` is in
  // [0, num_threads()) and no two calls running at once share it. The first
  // exception a call throws is rethrown here, after the others finished;
  // indices not yet started are then skipped. A ParallelFor called from
  // inside another one's fn (on any pool) runs serially on that thread, with
  // the outer call's slot, which no other running call holds.
  void ParallelFor(int n, const std::function<void(int i, int slot)>& fn);

 private:
  struct Job;
  void WorkerLoop(int slot);
  static void RunJob(Job* job, int slot);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::mutex loop_mutex_;  // one ParallelFor at a time per pool
  Job* job_ = nullptr;     // the loop being run, under mutex_
  long long generation_ = 0;
  bool stop_ = false;
};

// The process's pool, made on first use with SetGlobalThreadCount's count
// (default 0: all cores). Setting the count after first use throws
// std::logic_error; a count above kMaxThreads (modules/core/limits.h)
// OptionError.
ThreadPool& GlobalThreadPool();
void SetGlobalThreadCount(int num_threads);

}  // namespace retrotrack
