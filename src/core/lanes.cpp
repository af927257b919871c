#include "core/lanes.h"

#include <chrono>
#include <string>

#include "core/error.h"

namespace terracut {

namespace {
inline void cpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

/// How long the helper polls for the next job before it sleeps on its condition variable: a
/// step's parallel parts follow each other within this, so only a step's first one (or its
/// prepare()) pays the wake-up, while between steps (rendering, particles) the helper does
/// not hold a core. The clock only paces the waiting; no result depends on it.
constexpr std::chrono::microseconds kSpin{250};

/// Polls until ready() or the spin time is over; false if it is over.
template <class Ready>
bool spinUntil(Ready&& ready) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (int polls = 1;; ++polls) {
    if (ready()) return true;
    cpuRelax();
    if ((polls & 63) == 0 && std::chrono::steady_clock::now() > until) return false;
  }
}
}  // namespace

Lanes::Lanes(int threads) {
  if (threads != 1 && threads != 2) {
    throw Error("threads must be 1 or 2 (the step splits into two lanes), not " + std::to_string(threads));
  }
  if (threads == 2) helper_ = std::thread([this] { helperLoop(); });
}

Lanes::~Lanes() {
  if (!helper_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  helper_.join();
}

void Lanes::helperLoop() {
  for (;;) {
    auto posted = [&] { return state_.load(std::memory_order_acquire) == kPosted; };
    if (!spinUntil(posted)) {
      std::unique_lock<std::mutex> lock(mutex_);
      const unsigned long nudges = nudges_;
      sleeping_ = true;
      wake_.wait(lock, [&] { return stop_ || nudges_ != nudges || posted(); });
      sleeping_ = false;
      if (stop_) return;
      continue;  // poll again (a nudge: the work follows soon)
    }
    int expected = kPosted;
    if (!state_.compare_exchange_strong(expected, kTaken, std::memory_order_acq_rel)) continue;  // taken back
    try {
      (*job_)();
    } catch (...) {
      job_error_ = std::current_exception();
    }
    state_.store(kDone, std::memory_order_release);
  }
}

void Lanes::prepare() {
  if (!helper_.joinable()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!sleeping_) return;
  ++nudges_;
  wake_.notify_one();
}

void Lanes::run(const std::function<void()>& lane0, const std::function<void()>& lane1) {
  if (!helper_.joinable()) {
    lane0();
    lane1();
    return;
  }
  job_ = &lane1;
  job_error_ = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_.store(kPosted, std::memory_order_release);
    if (sleeping_) wake_.notify_one();
  }
  std::exception_ptr error;
  try {
    lane0();
  } catch (...) {
    error = std::current_exception();
  }
  int expected = kPosted;
  if (state_.compare_exchange_strong(expected, kIdle, std::memory_order_acq_rel)) {
    // The helper has not started lane 1 (still waking up): run it here.
    job_ = nullptr;
    if (error) std::rethrow_exception(error);
    lane1();
    return;
  }
  auto finished = [&] { return state_.load(std::memory_order_acquire) == kDone; };
  while (!spinUntil(finished)) std::this_thread::yield();
  state_.store(kIdle, std::memory_order_relaxed);
  job_ = nullptr;
  if (error) std::rethrow_exception(error);
  if (job_error_) std::rethrow_exception(job_error_);
}

void Lanes::forEach(int n, const std::function<void(int)>& f) {
  if (n <= 0) return;
  if (!helper_.joinable() || n == 1) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  // Items claimed one at a time from a shared counter: slices cost from nothing (inactive)
  // to a minimisation with several local minima, so fixed halves would balance poorly.
  std::atomic<int> next{0};
  const std::function<void()> work = [&] {
    for (int i = next.fetch_add(1, std::memory_order_relaxed); i < n; i = next.fetch_add(1, std::memory_order_relaxed)) f(i);
  };
  run(work, work);
}

void Lanes::forRanges(int n, int split, const std::function<void(int)>& f) {
  if (n <= 0) return;
  const int m = split < 0 ? 0 : split > n ? n : split;
  if (!helper_.joinable() || m == 0 || m == n) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  run([&] { for (int i = 0; i < m; ++i) f(i); }, [&] { for (int i = m; i < n; ++i) f(i); });
}

}  // namespace terracut
