// A minimal work queue for independent trials (internal: not installed).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace elbowcal {

// Calls task(i) for every i in [0, n) on min(jobs, n) threads (jobs <= 0: one per core), each
// index exactly once, claimed in increasing order. Once a task throws, no further index is
// started; the first exception is rethrown after every thread has stopped.
template <class Task>
void ParallelFor(size_t n, int jobs, Task&& task) {
  if (jobs <= 0) jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex mu;
  auto worker = [&] {
    for (size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        task(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        next = n;
      }
    }
  };
  std::vector<std::thread> pool;
  const size_t threads = std::min<size_t>(jobs, std::max<size_t>(1, n));
  for (size_t j = 0; j < threads; ++j) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace elbowcal
