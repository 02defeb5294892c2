#include "thread_pool.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace clrt {

namespace {

/// Marks the thread as running a job while it lives: a batch started from inside a job (a
/// tracer called from a build's task, say) runs on its caller instead of waiting for the pool.
struct InJob {
  static thread_local bool active;
  bool was = active;
  InJob() { active = true; }
  ~InJob() { active = was; }
};
thread_local bool InJob::active = false;

/// Threads kept for every parallel loop and woken for each batch of jobs (a thread start
/// costs about as much as binning a thousand primitives).
class JobPool {
 public:
  using Job = std::function<void(size_t, unsigned)>;

  static JobPool& instance() {
    static JobPool pool;
    return pool;
  }

  /// Runs job(i, worker) for i in [0, count) on the caller (worker 0) and up to threads - 1
  /// pool threads (workers 1, 2, ...), in index order from a shared counter; rethrows the
  /// first exception a job threw.
  void run(unsigned threads, size_t count, const Job& job) {
    std::lock_guard<std::mutex> one_batch(run_mutex_);
    const unsigned helpers = unsigned(std::min<size_t>(threads - 1, count - 1));
    {
      std::lock_guard<std::mutex> lock(mutex_);
      while (threads_.size() < helpers) {
        try {
          threads_.emplace_back([this] { work_loop(); });
        } catch (const std::system_error&) {
          break;  // fewer helpers than asked for: the caller takes their jobs
        }
      }
      job_ = &job;
      count_ = count;
      next_ = 0;
      wanted_ = helpers;
      joined_ = active_ = 0;
      error_ = nullptr;
      open_ = true;
      ++batch_;
    }
    wake_.notify_all();
    work(0);
    std::unique_lock<std::mutex> lock(mutex_);
    open_ = false;
    done_.wait(lock, [this] { return active_ == 0; });
    job_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

  ~JobPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : threads_) t.join();
  }

 private:
  JobPool() = default;

  void work(unsigned worker) {
    InJob in_job;
    try {
      for (size_t i; (i = next_.fetch_add(1)) < count_;) (*job_)(i, worker);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
      next_ = count_;
    }
  }

  void work_loop() {
    uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || (open_ && batch_ != seen); });
      if (stop_) return;
      seen = batch_;
      if (joined_ >= wanted_) continue;
      const unsigned worker = ++joined_;
      ++active_;
      lock.unlock();
      work(worker);
      lock.lock();
      if (--active_ == 0) done_.notify_all();
    }
  }

  std::mutex run_mutex_, mutex_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> threads_;
  const Job* job_ = nullptr;
  size_t count_ = 0;
  std::atomic<size_t> next_{0};
  unsigned wanted_ = 0, joined_ = 0, active_ = 0;
  uint64_t batch_ = 0;
  bool open_ = false, stop_ = false;
  std::exception_ptr error_;
};


}  // namespace

void run_jobs(unsigned threads, size_t count, const std::function<void(size_t, unsigned)>& job) {
  if (threads <= 1 || count <= 1 || InJob::active) {
    for (size_t i = 0; i < count; ++i) job(i, 0u);
    return;
  }
  JobPool::instance().run(threads, count, job);
}

unsigned thread_count(int threads) {
  return threads > 0 ? unsigned(threads) : std::max(1u, std::thread::hardware_concurrency());
}

void parallel_for(size_t n, int threads, const std::function<void(size_t, size_t)>& body) {
  const size_t chunk = 1024;
  const size_t chunks = (n + chunk - 1) / chunk;
  run_jobs(thread_count(threads), chunks, [&](size_t j, unsigned) { body(j * chunk, std::min(n, (j + 1) * chunk)); });
}

}  // namespace clrt
