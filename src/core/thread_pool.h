#pragma once
/// The one pool of worker threads of the library: the BVH builders, the host tracer, the host
/// renderer, the benchmark and the Python module run their parallel loops on it. Threads are
/// started once, when a loop first needs them, and kept; no call creates threads after that.
#include <cstddef>
#include <functional>

namespace clrt {

/// Runs job(i, worker) for i in [0, count) on the caller (worker 0) and up to threads - 1 pool
/// threads (workers 1, 2, ...), taking indices in order from a shared counter, and rethrows the
/// first exception a job threw. The caller works on the batch too and then waits only for the
/// workers that joined it, so a worker that wakes late delays nothing. Batches from different
/// threads run one after another; a batch started from inside a job runs on its caller alone.
void run_jobs(unsigned threads, size_t count, const std::function<void(size_t, unsigned)>& job);

/// Runs body(begin, end) over [0, n) in chunks of 1024 on the given number of threads (0: one
/// per hardware thread), through run_jobs.
void parallel_for(size_t n, int threads, const std::function<void(size_t, size_t)>& body);

/// Threads for `threads` (0: one per hardware thread, at least 1).
unsigned thread_count(int threads);

}  // namespace clrt
