// One parallel loop for every pool of threads in the program: indices are handed out one at a
// time from a shared counter, so a slow index never holds the others back.
#pragma once

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace dispatcher {

// Calls body(index, thread) once for every index in [0, count), on at most `threads` threads
// (the calling one among them); `thread` is in [0, threads) and no two calls at once share it,
// so it can pick a per-thread slot. Which thread gets which index is not fixed: a body whose
// result must not depend on the thread count writes only what its index determines. The first
// exception a body throws stops the handing out and is rethrown once every thread has finished.
inline void parallel_for(long long count, int threads,
                         const std::function<void(long long index, int thread)>& body) {
  if (count <= 0) return;
  const int n = static_cast<int>(std::clamp<long long>(threads, 1, count));
  std::atomic<long long> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto work = [&](int thread) {
    for (long long i; (i = next.fetch_add(1)) < count;) {
      try {
        body(i, thread);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(count);
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(n - 1));
  for (int t = 1; t < n; ++t) {
    try {
      pool.emplace_back(work, t);
    } catch (const std::system_error&) {
      break;  // no more threads to be had: those running share the rest
    }
  }
  work(0);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// Calls body() on a thread of its own with a stack of `bytes` (reserved address space; pages
// are used as the stack grows) and waits for it, rethrowing what body throws. For deep
// recursion bounded by a depth limit rather than by whatever stack the caller has (a render
// thread, a sanitizer's larger frames). Without a thread to be had, body runs here.
inline void run_with_stack(std::size_t bytes, const std::function<void()>& body) {
  struct Call {
    const std::function<void()>* body;
    std::exception_ptr error;
  } call{&body, nullptr};
  auto trampoline = [](void* p) -> void* {
    auto* c = static_cast<Call*>(p);
    try {
      (*c->body)();
    } catch (...) {
      c->error = std::current_exception();
    }
    return nullptr;
  };
  pthread_attr_t attr;
  pthread_t thread;
  const bool made = pthread_attr_init(&attr) == 0 && pthread_attr_setstacksize(&attr, bytes) == 0 &&
                    pthread_create(&thread, &attr, trampoline, &call) == 0;
  pthread_attr_destroy(&attr);
  if (!made) {
    body();
    return;
  }
  pthread_join(thread, nullptr);
  if (call.error) std::rethrow_exception(call.error);
}

}  // namespace dispatcher
