// One doctest main shared by every tests/<module>/ executable.
//
// A run with a test-case filter (--test-case=NAME, -tc=NAME: how CTest runs each test case,
// doctest_discover_tests) that no test case passes fails: CTest cuts a name at its first ';'
// (a list separator in CMake), and the filter of the cut name matched nothing, so such a test
// ran no assertion and passed. 25 test cases ran that way in CTest until 2026-12-25
// (docs/testing.md, "How CTest runs the test cases").
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>

namespace {

unsigned passing_filters = 0;  ///< test cases that passed the filters in the last run
bool run_ended = false;

/// A listener that keeps the count of test cases the filters let through.
struct FilterCount : doctest::IReporter {
  explicit FilterCount(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats& stats) override {
    passing_filters = stats.numTestCasesPassingFilters;
    run_ended = true;
  }
  void test_case_start(const doctest::TestCaseData&) override {}
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};

}  // namespace

REGISTER_LISTENER("filter_count", 1, FilterCount);

int main(int argc, char** argv) {
  doctest::Context context(argc, argv);
  const int result = context.run();
  if (context.shouldExit()) return result;  // --help, --list-test-cases, ...
  const char* filter = nullptr;
  for (int i = 1; i < argc; ++i) {
    for (const char* flag : {"--test-case=", "-tc=", "--dt-test-case=", "--dt-tc="}) {
      if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0) filter = argv[i] + std::strlen(flag);
    }
  }
  if (filter != nullptr && run_ended && passing_filters == 0) {
    std::fprintf(stderr,
                 "no test case matches the filter \"%s\": a name cut short (CTest cuts a test name at a ';')? "
                 "run with --list-test-cases\n",
                 filter);
    return result != 0 ? result : 1;
  }
  return result;
}
