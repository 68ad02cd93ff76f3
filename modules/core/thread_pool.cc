#include "modules/core/thread_pool.h"

#include <atomic>
#include <memory>
#include <stdexcept>
#include <string>

#include "modules/core/errors.h"
#include "modules/core/limits.h"

namespace retrotrack {

namespace {
// The slot of the ParallelFor call this thread is running, -1 outside one.
thread_local int current_slot = -1;
}  // namespace

struct ThreadPool::Job {
  const std::function<void(int, int)>* fn = nullptr;
  int n = 0;
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  int running = 0;  // threads inside RunJob, under the pool's mutex_
  std::exception_ptr error;
  std::mutex error_mutex;
};

ThreadPool::ThreadPool(int num_threads) {
  if (num_threads <= 0) {
    num_threads = static_cast<int>(std::thread::hardware_concurrency());
  }
  for (int slot = 1; slot < std::max(1, num_threads); ++slot) {
    workers_.emplace_back(&ThreadPool::WorkerLoop, this, slot);
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::RunJob(Job* job, int slot) {
  const int outer = current_slot;
  current_slot = slot;
  for (int i; !job->failed.load() && (i = job->next.fetch_add(1)) < job->n;) {
    try {
      (*job->fn)(i, slot);
    } catch (...) {
      std::lock_guard<std::mutex> lock(job->error_mutex);
      if (!job->error) job->error = std::current_exception();
      job->failed = true;
    }
  }
  current_slot = outer;
}

void ThreadPool::WorkerLoop(int slot) {
  long long seen = 0;
  for (;;) {
    Job* job = nullptr;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock,
                 [&] { return stop_ || (job_ != nullptr && generation_ != seen); });
      if (stop_) return;
      seen = generation_;
      job = job_;
      ++job->running;
    }
    RunJob(job, slot);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --job->running;
    }
    wake_.notify_all();
  }
}

void ThreadPool::ParallelFor(int n, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  if (current_slot >= 0 || workers_.empty() || n == 1) {
    // Serially, on this thread's slot (0 outside a loop), which a loop
    // nested in fn then keeps.
    const int outer = current_slot;
    current_slot = outer >= 0 ? outer : 0;
    try {
      for (int i = 0; i < n; ++i) fn(i, current_slot);
    } catch (...) {
      current_slot = outer;
      throw;
    }
    current_slot = outer;
    return;
  }
  std::lock_guard<std::mutex> loop_lock(loop_mutex_);
  Job job;
  job.fn = &fn;
  job.n = n;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &job;
    ++generation_;
  }
  wake_.notify_all();
  RunJob(&job, 0);
  {
    // Every index is taken; wait for the workers still running one, then
    // retire the job so that no late worker picks it up.
    std::unique_lock<std::mutex> lock(mutex_);
    job_ = nullptr;
    wake_.wait(lock, [&] { return job.running == 0; });
  }
  if (job.error) std::rethrow_exception(job.error);
}

namespace {
std::mutex global_mutex;
int global_count = 0;
std::unique_ptr<ThreadPool> global_pool;
}  // namespace

ThreadPool& GlobalThreadPool() {
  std::lock_guard<std::mutex> lock(global_mutex);
  if (!global_pool) global_pool = std::make_unique<ThreadPool>(global_count);
  return *global_pool;
}

void SetGlobalThreadCount(int num_threads) {
  if (num_threads > kMaxThreads) {
    // Asked for 100000, the pool would spend minutes starting threads.
    throw OptionError("threads: " + std::to_string(num_threads) +
                      " worker threads asked for, more than the " +
                      std::to_string(kMaxThreads) + " allowed");
  }
  std::lock_guard<std::mutex> lock(global_mutex);
  if (global_pool) {
    if (num_threads == global_count) return;
    throw std::logic_error("SetGlobalThreadCount: the global thread pool is in use");
  }
  global_count = num_threads;
}

}  // namespace retrotrack
