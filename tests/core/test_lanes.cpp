// Lanes (src/core/lanes.h): both lanes run, every item once, errors reach the caller, and the
// thread count is checked. Thread-count invariance of whole runs: tests/sim/test_threads.cpp.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "core/lanes.h"

using namespace terracut;

TEST_CASE("Lanes: 1 or 2 threads, anything else is an error that names the value") {
  CHECK(Lanes(1).threads() == 1);
  CHECK(Lanes(2).threads() == 2);
  for (int bad : {0, 3, -1}) {
    CAPTURE(bad);
    try {
      Lanes l(bad);
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(std::string(e.what()).find(std::to_string(bad)) != std::string::npos);
    }
  }
}

TEST_CASE("Lanes::run runs both lanes once per call, lane 1 on the helper or the caller") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    Lanes lanes(threads);
    const std::thread::id caller = std::this_thread::get_id();
    int a = 0, b = 0, lane1_elsewhere = 0;
    for (int r = 0; r < 2000; ++r) {
      lanes.run([&] { ++a; }, [&] {
        ++b;
        if (std::this_thread::get_id() != caller) ++lane1_elsewhere;
      });
      REQUIRE(a == r + 1);
      REQUIRE(b == r + 1);
    }
    if (threads == 1) CHECK(lane1_elsewhere == 0);
    // With two threads lane 1 runs on the helper unless the caller finished lane 0 first and
    // took it back; over 2000 calls both happen, but neither is guaranteed: only report.
    MESSAGE(threads << " thread(s): lane 1 ran on the helper " << lane1_elsewhere << " of 2000 times");
  }
}

TEST_CASE("Lanes::forEach calls every item exactly once, for any count") {
  for (int threads : {1, 2}) {
    for (int n : {0, 1, 2, 3, 50, 1000}) {
      CAPTURE(threads);
      CAPTURE(n);
      Lanes lanes(threads);
      std::vector<std::atomic<int>> calls(static_cast<size_t>(n));
      for (int r = 0; r < 20; ++r) lanes.forEach(n, [&](int i) { calls[size_t(i)].fetch_add(1); });
      for (int i = 0; i < n; ++i) {
        CAPTURE(i);
        CHECK(calls[size_t(i)].load() == 20);
      }
    }
  }
}

TEST_CASE("Lanes::forRanges calls every item once, each range in order on one thread, for any split") {
  for (int threads : {1, 2}) {
    Lanes lanes(threads);
    for (int n : {0, 1, 2, 7, 50}) {
      for (int split : {-3, 0, 1, n / 2, n - 1, n, n + 4}) {
        CAPTURE(threads);
        CAPTURE(n);
        CAPTURE(split);
        const int m = std::clamp(split, 0, n);
        std::vector<int> calls(static_cast<size_t>(n), 0);
        std::vector<std::thread::id> by(static_cast<size_t>(n));
        std::vector<int> order0, order1;  // each written by the one thread running its range
        // Items of 20 us, the helper woken first: then it takes lane 1 before the caller is
        // done with lane 0, and a range run on the wrong lane shows (with instant items the
        // caller often runs both).
        lanes.prepare();
        lanes.forRanges(n, split, [&](int i) {
          const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(20);
          while (std::chrono::steady_clock::now() < until) {
          }
          ++calls[size_t(i)];
          by[size_t(i)] = std::this_thread::get_id();
          (i < m ? order0 : order1).push_back(i);
        });
        for (int i = 0; i < n; ++i) {
          CAPTURE(i);
          CHECK(calls[size_t(i)] == 1);
          // One thread per range: every item of a range ran where its first item did; lane 0,
          // the items below the split, on the caller.
          CHECK(by[size_t(i)] == by[size_t(i < m ? 0 : m)]);
          if (i < m) CHECK(by[size_t(i)] == std::this_thread::get_id());
        }
        for (size_t q = 0; q < order0.size(); ++q) CHECK(order0[q] == int(q));
        for (size_t q = 0; q < order1.size(); ++q) CHECK(order1[q] == m + int(q));
        CHECK(int(order0.size()) == m);
        CHECK(int(order1.size()) == n - m);
      }
    }
  }
}

TEST_CASE("Lanes: an exception in either lane or in an item reaches the caller, and the lanes still work") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    Lanes lanes(threads);
    CHECK_THROWS_WITH_AS(lanes.run([] { throw std::runtime_error("lane 0"); }, [] {}), "lane 0", std::runtime_error);
    CHECK_THROWS_WITH_AS(lanes.run([] {}, [] { throw std::runtime_error("lane 1"); }), "lane 1", std::runtime_error);
    CHECK_THROWS_WITH_AS(lanes.forEach(100, [](int i) { if (i == 37) throw std::runtime_error("item 37"); }),
                         "item 37", std::runtime_error);
    CHECK_THROWS_WITH_AS(lanes.forRanges(100, 50, [](int i) { if (i == 73) throw std::runtime_error("item 73"); }),
                         "item 73", std::runtime_error);
    std::atomic<int> sum{0};
    lanes.forEach(10, [&](int i) { sum += i; });
    CHECK(sum.load() == 45);
  }
}

TEST_CASE("Lanes: prepare() before work and idle periods between calls change nothing") {
  Lanes lanes(2);
  for (int r = 0; r < 5; ++r) {
    lanes.prepare();
    lanes.prepare();  // twice: harmless
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // the helper goes to sleep
    std::atomic<int> items{0};
    lanes.forEach(64, [&](int) { ++items; });
    CHECK(items.load() == 64);
  }
}
