// The streamed forces.json (src/sim/step_log.*) is byte for byte the document built in
// memory, and the volume budget's closure (src/sim/volume_budget.h) by hand.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "sim/step_log.h"
#include "sim/volume_budget.h"

using namespace terracut;
using nlohmann::json;

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_CASE("the streamed log equals dump(1) of the whole document") {
  const auto path = std::filesystem::temp_directory_path() / "terracut_test_step_log.json";
  const json meta = {{"scene", "s"}, {"steps", 3}, {"units", {{"length", "m"}}}, {"list", {1, 2}}};
  std::vector<json> steps;
  for (int i = 0; i < 3; ++i) {
    steps.push_back({{"step", i + 1},
                     {"t", 0.01 * (i + 1)},
                     {"fee", {{"force", {1.5, -2.0, 1e-300}}, {"name", "a\nb \"q\""}}},
                     {"slices", json::array({{{"index", i}, {"line", {{0, 1, 2}, {3, 4, 5}}}}})},
                     {"empty", json::array()},
                     {"obj", json::object()}});
  }
  for (size_t n : {size_t(0), size_t(1), size_t(3)}) {
    CAPTURE(n);
    {
      StepLogWriter w(path, meta);
      for (size_t i = 0; i < n; ++i) w.append(steps[i]);
      w.finish();
    }
    json all = json::array();
    for (size_t i = 0; i < n; ++i) all.push_back(steps[i]);
    const json doc = {{"meta", meta}, {"steps", all}};
    CHECK(slurp(path) == doc.dump(1) + "\n");
  }
  std::filesystem::remove(path);
}

TEST_CASE("a forces.json that cannot be written is an OutputError naming the file and the OS's reason") {
  // /dev/full takes open() and fails every write with ENOSPC, as a full disk. The writer threw
  // terracut::Error "cannot write PATH" (exit 2, bad input) without the reason, and only at
  // finish(), after the whole run.
  if (!std::filesystem::exists("/dev/full")) return;
  const json meta = {{"scene", "s"}};
  const json record = {{"step", 1}, {"pad", std::string(1000, 'x')}};
  {  // the stream's buffer fills within 100 records: append() throws, the run stops there
    StepLogWriter w("/dev/full", meta);
    int appended = 0;
    try {
      for (; appended < 100; ++appended) w.append(record);
      FAIL("100 kB went to /dev/full without an error");
    } catch (const OutputError& e) {
      CHECK(std::string(e.what()) == "cannot write /dev/full: No space left on device");
    }
    CHECK(appended < 100);
  }
  {  // a log smaller than the stream's buffer: finish() throws
    StepLogWriter w("/dev/full", meta);
    w.append({{"step", 1}});
    CHECK_THROWS_WITH_AS(w.finish(), "cannot write /dev/full: No space left on device", OutputError);
  }
  // A folder that does not exist: the reason too.
  const auto missing = std::filesystem::temp_directory_path() / "terracut_no_such_dir" / "forces.json";
  CHECK_THROWS_WITH_AS(StepLogWriter(missing, meta), ("cannot create " + missing.string() + ": No such file or directory").c_str(),
                       OutputError);
}

TEST_CASE("VolumeBudget: the terms close on the initial volume, discarded only without particles") {
  VolumeBudget b(10.0, false);
  b.addRemoved(0.25);
  b.setSoil(9.75);
  b.endStep();
  CHECK(b.discarded() == 0.25);
  CHECK(b.total() == 10.0);
  CHECK(b.relativeError() == 0.0);
  b.setSoil(9.5);  // soil lost without a matching removal: 2.5% error
  b.endStep();
  CHECK(b.relativeError() == doctest::Approx(0.025).scale(0).epsilon(1e-12));
  CHECK(b.maxRelativeError() == doctest::Approx(0.025).scale(0).epsilon(1e-12));
  CHECK(b.carried() == 0.0);

  VolumeBudget p(8.0, true);
  p.addRemoved(1.0);
  p.setSoil(7.0);
  p.setParticles(0.5, 0.25, 0.25, 0.0);  // live + pending + lost = removed
  p.endStep();
  CHECK(p.discarded() == 0.0);
  CHECK(p.particles() == 0.75);
  CHECK(p.total() == 8.0);
  CHECK(p.maxRelativeError() == 0.0);

  // Carried soil (a bucket's) is a term of its own: the same removal, a quarter of it carried.
  VolumeBudget q(8.0, true);
  q.addRemoved(1.0);
  q.setSoil(7.0);
  q.setParticles(0.25, 0.25, 0.25, 0.25);
  q.endStep();
  CHECK(q.carried() == 0.25);
  CHECK(q.total() == 8.0);
  CHECK(q.relativeError() == 0.0);
  q.setParticles(0.25, 0.25, 0.25, 0.0);  // the carried quarter unaccounted: 1/32 of the initial
  CHECK(q.relativeError() == doctest::Approx(0.25 / 8.0).scale(0).epsilon(1e-12));
}
