// Replays every file of the fuzz corpora (fuzz/corpus/<name>/ seeds and
// fuzz/regressions/<name>/, where each input a fuzzer found to crash, leak or hang is kept
// once fixed) through the harnesses of fuzz/harnesses.h, in the normal build: a regression
// fails here (or under the sanitizer step, tools/sanitize.sh) without needing clang.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "../../fuzz/harnesses.h"

namespace fs = std::filesystem;

namespace {

int replay(const std::string& name, int (*harness)(const uint8_t*, size_t)) {
  int files = 0;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = fs::path(TERRACUT_SOURCE_DIR) / "fuzz" / kind / name;
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> paths;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename() != ".keep") paths.push_back(e.path());
    std::sort(paths.begin(), paths.end());
    for (const fs::path& p : paths) {
      CAPTURE(p.string());
      std::ifstream in(p, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      // The harness returns 0 and lets only terracut::Error through internally; anything else
      // (another exception) fails here.
      CHECK_NOTHROW(harness(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
      ++files;
    }
  }
  return files;
}

}  // namespace

TEST_CASE("fuzz corpora replay without errors other than terracut::Error") {
  CHECK(replay("scene_loader", terracut::fuzz::sceneLoader) >= 8);
  CHECK(replay("set_parser", terracut::fuzz::setParser) >= 3);
  CHECK(replay("obj_loader", terracut::fuzz::objLoader) >= 5);
  CHECK(replay("pgm_loader", terracut::fuzz::pgmLoader) >= 2);
}
