// docs/scene_keys.md is generated from the key table; this fails when the two differ, so the
// documentation cannot drift from the loader (STYLE.md, "Scene files").
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "scene/scene.h"
#include "scene/schema.h"

namespace {

const char* const kRegenerate =
    "docs/scene_keys.md is out of date with src/scene/schema_table.cpp; regenerate it with\n"
    "  terracut keys --markdown > docs/scene_keys.md\n"
    "(from the project root, with a freshly built terracut).";

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("docs/scene_keys.md equals the generated key table") {
  const std::string path = std::string(TERRACUT_SOURCE_DIR) + "/docs/scene_keys.md";
  const std::string committed = slurp(path);
  const std::string generated = terracut::sceneKeysMarkdown();
  if (committed != generated) {
    // Name the first differing line so the failure is readable without a diff tool.
    std::istringstream a(committed), b(generated);
    std::string la, lb;
    int line = 0;
    while (true) {
      ++line;
      const bool ea = !std::getline(a, la), eb = !std::getline(b, lb);
      if (ea || eb || la != lb) break;
    }
    FAIL(kRegenerate << "\nfirst difference at line " << line << ":\n  docs:      " << la
                     << "\n  generated: " << lb);
  }
  CHECK(committed == generated);
}

TEST_CASE("the key table documents every key the loader accepts") {
  for (const terracut::schema::Key& k : terracut::schema::keys()) {
    CAPTURE(k.path);
    CHECK(!k.description.empty());
    CHECK(terracut::sceneKeysMarkdown().find("`" + k.path + "`") != std::string::npos);
    // Angles carry _deg in files (docs/model.md section 1).
    if (k.unit == "deg" || k.unit == "deg/s") CHECK(k.path.find("_deg") != std::string::npos);
  }
}

TEST_CASE("terracut keys --markdown prints the same text") {
  // Written into the working directory (the build tree under CTest), never into docs/.
  const std::string tmp = "scene_keys_check.md";
  const std::string cmd = std::string("\"") + TERRACUT_BINARY + "\" keys --markdown > " + tmp;
  REQUIRE(std::system(cmd.c_str()) == 0);
  CHECK(slurp(tmp) == terracut::sceneKeysMarkdown());
  std::remove(tmp.c_str());
}
