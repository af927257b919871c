// The layering of the modules (docs/model.md section 1): the model modules (levelset,
// cutting, particles, mesh, render) and core own their configuration and never include the
// scene, the simulation or the command (`scene/`, `sim/`, `app/`). Scans the sources.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

TEST_CASE("no model module includes scene/, sim/ or app/") {
  const fs::path src = fs::path(TERRACUT_SOURCE_DIR) / "src";
  int files = 0;
  for (const char* module : {"core", "levelset", "cutting", "particles", "mesh", "render"}) {
    REQUIRE(fs::is_directory(src / module));
    for (const auto& entry : fs::recursive_directory_iterator(src / module)) {
      if (!entry.is_regular_file()) continue;
      const std::string ext = entry.path().extension().string();
      if (ext != ".h" && ext != ".cpp") continue;
      ++files;
      std::ifstream in(entry.path());
      std::string line;
      int n = 0;
      while (std::getline(in, line)) {
        ++n;
        for (const char* upper : {"#include \"scene/", "#include \"sim/", "#include \"app/"}) {
          if (line.find(upper) != std::string::npos) {
            FAIL_CHECK(fs::relative(entry.path(), src).string() << ":" << n << " includes an upper layer: " << line);
          }
        }
      }
    }
  }
  CHECK(files > 40);
}
