// Two lanes of work per step (docs/performance.md "Threads"): the step's parallel parts (the
// tool plane fit and its refinement; the slope march's two halves, each with its slices'
// lines; the tip walk and FEE per slice) are written as work for lane 0 and lane 1, or as a
// loop over items whose results do not depend on the lane that computes them. With one thread
// both lanes run on the caller, one after the other; with two, lane 1 runs on a helper thread.
// The split is fixed, never the thread count's, so results are bit-identical for 1 and 2
// threads (tests/core/test_lanes.cpp, tests/sim/test_threads.cpp). The carve runs in two lanes
// of block columns (CarveOptions::lanes), each lane writing only its own blocks, and orders
// what it returns as a single pass does, so one lane gives the same bits
// (src/levelset/carve.cpp, tests/levelset/test_carve.cpp).
#pragma once

#include <atomic>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace terracut {

class Lanes {
 public:
  /// threads: 1 (both lanes on the caller) or 2 (lane 1 on a helper thread); else throws Error.
  explicit Lanes(int threads = 1);
  ~Lanes();
  Lanes(const Lanes&) = delete;
  Lanes& operator=(const Lanes&) = delete;

  int threads() const { return helper_.joinable() ? 2 : 1; }

  /// Runs lane0() and lane1() (on the caller and the helper with two threads, else lane0 then
  /// lane1) and returns when both are done. When the helper has not started lane 1 by the
  /// time lane 0 is done, the caller runs it. An exception of either is rethrown here (lane
  /// 0's first; lane 1 is then not started if it had not been). Not reentrant: a lane must
  /// not call run() again.
  void run(const std::function<void()>& lane0, const std::function<void()>& lane1);

  /// f(i) for i in [0, n), the items shared out in order between the lanes. f must write
  /// only item i's own results (the order items run in is not fixed with two threads).
  void forEach(int n, const std::function<void(int)>& f);

  /// f(i) for i in [0, n): lane 0 the items below `split` (clamped to [0, n]), lane 1 the
  /// rest, each range in increasing order. For items of a few microseconds or less, where
  /// forEach's claims cost more than the items: each claim moves the shared counter's cache
  /// line between the cores, and neighbouring items' results, written by either thread, share
  /// lines. Contiguous ranges keep each thread's writes together. f must write only item i's
  /// own results.
  void forRanges(int n, int split, const std::function<void(int)>& f);

  /// A hint that run(), forEach() or forRanges() follows soon: a sleeping helper wakes now,
  /// so that it is polling when the work comes (the wake-up takes tens of microseconds on a
  /// virtual machine). Does nothing with one thread.
  void prepare();

 private:
  void helperLoop();

  // The job's state: the caller posts it (kPosted); the helper takes it (kTaken) and marks it
  // kDone, or the caller, done with lane 0 before the helper took lane 1, takes it back
  // (kIdle) and runs lane 1 itself.
  static constexpr int kIdle = 0, kPosted = 1, kTaken = 2, kDone = 3;

  std::thread helper_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool sleeping_ = false;    ///< the helper waits on wake_ (guarded by mutex_)
  bool stop_ = false;        ///< guarded by mutex_
  unsigned long nudges_ = 0; ///< prepare() calls (guarded by mutex_)
  const std::function<void()>* job_ = nullptr;
  std::exception_ptr job_error_;
  std::atomic<int> state_{kIdle};
};

}  // namespace terracut
